"""The compiled right-hand side of the electromechanical planetary stage.

Purely torsional lumped-parameter model in translational coordinates (physics-notes §2, after Lin &
Parker 1999): ``u_c = r_c·θ_c``, ``u_s = r_bs·θ_s``, ``u_n = r_bp·θ_n``, ``u_r = r_br·θ_r`` with absolute
angles, mesh deflections

    δ_sn = u_s + u_n − cos α_sp·u_c − e_sn,     δ_rn = u_r − u_n − cos α_rp·u_c − e_rn,

and forces derived from ``V = ½·Σ k·δ²`` so their signs follow the δ definitions. The masses are
``M = diag((I_c + N·m_p·r_c²)/r_c², I_s/r_bs², I_p/r_bp², I_r/r_br²)`` plus the machines' inertias on
their shafts. The rigid-body null vector of K is ``u_c = 1, u_s = cos α_sp + cos α_rp, u_n = −cos α_rp``,
which with ``r_c·cos α_sp = r_bs + r_bp`` and ``r_c·cos α_rp = r_br − r_bp`` is exactly
``θ_s/θ_c = 1 + Z_r/Z_s``.

Mesh deflections are micrometres riding on angles that grow without bound, so the integrator works in
*relative* coordinates (:mod:`epicycle.dynamics.layout`): the carrier angle and speed, and the
deviations from rigid rotation ``x_s = u_s − (c_s + c_r)·u_c``, ``x_n = u_n + c_r·u_c``, ``x_r = u_r``,
so that ``δ_sn = x_s + x_n − e_sn`` and ``δ_rn = x_r − x_n − e_rn`` exactly.

The right-hand side :func:`evaluate` is assembled from three compiled parts — the meshes
(:func:`epicycle.dynamics.meshes.planet_meshes`), the machines and controller
(:func:`epicycle.dynamics.machines.machine_rates`) and the energy ledger
(:func:`epicycle.dynamics.ledger.ledger_rates`) — and is used both by the C callback handed to the
solver and by the per-sample channel computation, so the two can never disagree.

numba caches each compiled function against the *content* (a hash) of its own source file, so
touching a file does not rebuild anything: after editing a part, change this file too (raise
``PARTS_REVISION``), or delete ``__pycache__``, so that the cached right-hand side is rebuilt.
"""

from __future__ import annotations

import math

import numpy as np
from numba import carray, cfunc, njit, types

from epicycle.dynamics.drivetrain import drivetrain_rates, hss_rates
from epicycle.dynamics.layout import (
    I_THC,
    I_VS,
    I_WC,
    I_XP,
    I_XS,
    N_PER_PLANET,
    N_SCALARS,
    P_CR,
    P_CS,
    P_DRIVE_CARRIER,
    P_GEN_DEMAND,
    P_GEN_KIND,
    P_GEN_RATIO,
    P_HSS_ON,
    P_LA,
    P_LD,
    P_LG,
    P_LQ,
    P_MC,
    P_MR,
    P_MS,
    P_N,
    P_NPAR,
    P_NSTATE,
    P_OMEGA_MESH,
    P_PITCH,
    P_RBR,
    P_RBS,
    P_RC,
    P_RING_C,
    P_RING_FREE,
    P_RING_K,
    P_TIME_PHASE,
    P_TURBINE_ON,
    P_ZR,
    P_ZS,
    hss_index,
    ledger_index,
    machines_index,
    pmsg_index,
    ring_index,
    rotor_index,
)
from epicycle.dynamics.ledger import ledger_rates
from epicycle.dynamics.machines import machine_rates
from epicycle.dynamics.meshes import planet_meshes
from epicycle.dynamics.pmsg import pmsg_rates
from epicycle.gears.stiffness import TWO_PI

#: Raised whenever a part inlined here changes (meshes, machines, ledger, gears/*): numba's cache
#: key is this file's content, and an unchanged file would keep serving the old compiled parts.
#: 2: the speed controller follows a set-point series.
#: 3: the planets' teeth oriented as assembled (meshes.planet_meshes).
#: 4: the permanent-magnet synchronous generator (pmsg.pmsg_rates) and its ledger terms.
#: 5: the wind turbine's rotor, low-speed shaft and ideal generator (drivetrain.drivetrain_rates).
#: 6: the evenly spaced time table's cell by one guess (defects.time_table); no 3P term when a = 0.
#: 7: the optional compliant high-speed shaft (drivetrain.hss_rates; pmsg_rates at a given speed).
PARTS_REVISION = 7


@njit(cache=True)
def evaluate(t: float, y: np.ndarray, p: np.ndarray, dy: np.ndarray, out: np.ndarray) -> None:
    """Right-hand side ``dy = f(t, y)``; when ``out`` is non-empty also the output channels
    (:data:`~epicycle.dynamics.layout.PER_PLANET` blocks, then the kernel scalars)."""
    n = int(p[P_N])
    record = out.shape[0] > 0
    rc, rbs, rbr = p[P_RC], p[P_RBS], p[P_RBR]
    cs, cr = p[P_CS], p[P_CR]
    mc, ms, mr = p[P_MC], p[P_MS], p[P_MR]
    csr = cs + cr
    ir = ring_index(n)
    th_c, w_c = y[I_THC], y[I_WC]
    x_s, v_s = y[I_XS], y[I_VS]
    x_r, v_r = y[ir], y[ir + 1]
    ud_c = rc * w_c
    ud_s = v_s + csr * ud_c
    w_s = ud_s / rbs
    th_s = (x_s + csr * rc * th_c) / rbs
    th_r = x_r / rbr
    w_r = v_r / rbr

    # mesh cycles (periods) of planet 1's sun and ring meshes and their rates; the gears' tooth
    # counts always advance at the angles' rates
    time_phase = p[P_TIME_PHASE] > 0.5
    rate_gs = p[P_ZS] * (w_s - w_c) / TWO_PI
    rate_gr = p[P_ZR] * (w_c - w_r) / TWO_PI
    if time_phase:
        cyc_s = p[P_OMEGA_MESH] * t / TWO_PI
        rate_s = p[P_OMEGA_MESH] / TWO_PI
        cyc_r, rate_r = cyc_s, rate_s
    else:
        cyc_s = p[P_ZS] * (th_s - th_c) / TWO_PI
        cyc_r = p[P_ZR] * (th_c - th_r) / TWO_PI
        rate_s, rate_r = rate_gs, rate_gr
    cycles = (cyc_s, rate_s, rate_gs, cyc_r, rate_r, rate_gr)
    f_c, f_s, f_r, pw_damp, pw_te, pw_par, elastic, kinetic_planets = planet_meshes(
        p, y, dy, out, t, n, th_c, w_c, th_s, th_r, x_s, v_s, x_r, v_r, cycles, time_phase
    )

    # machines and control
    drive_carrier = p[P_DRIVE_CARRIER] > 0.5
    w_in = w_c if drive_carrier else w_s
    w_out = w_s if drive_carrier else w_c
    im = machines_index(n)
    ia, integ, ig = y[im], y[im + 1], y[im + 2]
    d_ia, d_integ, d_ig, t_in, t_out, volts, v_cmd, t_motor, emf, t_gen, pw_in = machine_rates(
        p, t, w_in, w_out, ia, integ, ig
    )
    dy[im], dy[im + 1], dy[im + 2] = d_ia, d_integ, d_ig
    ip = pmsg_index(n)
    i_d, i_q = y[ip], y[ip + 1]
    v_d = v_q = pw_cu = pw_conv = 0.0
    hss = p[P_HSS_ON] > 0.5  # a compliant high-speed shaft: the generator has its own speed
    ih = hss_index(n)
    if p[P_GEN_KIND] > 0.5:
        w_m, ratio = (y[ih + 1], 1.0) if hss else (w_out, p[P_GEN_RATIO])
        d_id, d_iq, d_zd, d_zq, t_gen, v_d, v_q, pw_cu, pw_conv = pmsg_rates(
            p, w_m, ratio, i_d, i_q, y[ip + 2], y[ip + 3]
        )
        dy[ip], dy[ip + 1], dy[ip + 2], dy[ip + 3] = d_id, d_iq, d_zd, d_zq
        if not hss:
            t_out -= p[P_GEN_RATIO] * t_gen
        emf = math.sqrt(v_d * v_d + v_q * v_q)
    else:
        dy[ip] = dy[ip + 1] = dy[ip + 2] = dy[ip + 3] = 0.0
    t_lss, t_gen_out, pw_aero, pw_shaft, pw_gen, q_aero, wind, e_rotor = drivetrain_rates(
        p, t, y, dy, rotor_index(n), th_c, w_c, w_out
    )
    t_hss = 0.0
    if hss:
        brake = t_gen if p[P_GEN_KIND] > 0.5 else p[P_GEN_DEMAND]
        t_on_out, t_hss, e_hss = hss_rates(p, y, dy, ih, w_out, brake)
        t_gen_out += t_on_out
        e_rotor += e_hss
        if p[P_GEN_KIND] < 0.5:  # the ideal generator's shaft power, at its own speed
            pw_gen = brake * y[ih + 1]
    t_in += t_lss
    t_out += t_gen_out
    pw_in += pw_aero
    if drive_carrier:
        f_c += t_in / rc
        f_s += t_out / rbs
    else:
        f_s += t_in / rbs
        f_c += t_out / rc

    udd_c = f_c / mc
    udd_s = f_s / ms
    dy[I_THC] = w_c
    dy[I_WC] = udd_c / rc
    dy[I_XS] = v_s
    dy[I_VS] = udd_s - csr * udd_c
    for j in range(n):
        dy[I_XP + j] = y[I_XP + n + j]
        dy[I_XP + n + j] += cr * udd_c
    pw_ring = 0.0
    if p[P_RING_FREE] > 0.5:
        t_support = -p[P_RING_K] * th_r - p[P_RING_C] * w_r
        dy[ir] = v_r
        dy[ir + 1] = (f_r + t_support / rbr) / mr
        pw_ring = p[P_RING_C] * w_r * w_r
    else:
        dy[ir] = 0.0
        dy[ir + 1] = 0.0

    ledger_rates(
        p, dy, ledger_index(n), pw_in, ia, ig, w_in, w_out, pw_damp, pw_te, pw_par, pw_ring, pw_cu, pw_conv
    )
    dy[ledger_index(n) + 10] = pw_shaft
    dy[ledger_index(n) + 11] = pw_gen

    if record:
        o = N_PER_PLANET * n
        out[o + 0] = volts
        out[o + 1] = t_motor
        out[o + 2] = emf
        out[o + 3] = t_gen if (p[P_TURBINE_ON] < 0.5 or p[P_GEN_KIND] > 0.5) else p[P_GEN_DEMAND]
        out[o + 4] = v_cmd
        kinetic = 0.5 * mc * ud_c * ud_c + 0.5 * ms * ud_s * ud_s + kinetic_planets
        kinetic += 0.5 * mr * v_r * v_r
        magnetic = 0.5 * p[P_LA] * ia * ia + 0.5 * p[P_LG] * ig * ig
        magnetic += 0.75 * (p[P_LD] * i_d * i_d + p[P_LQ] * i_q * i_q)  # 1.5·½L·i², amplitude-invariant
        support = 0.5 * p[P_RING_K] * th_r * th_r
        out[o + 5] = kinetic + elastic + magnetic + support + e_rotor
        out[o + 6] = q_aero
        out[o + 7] = t_lss
        out[o + 8] = wind
        out[o + 9] = p[P_PITCH]
        out[o + 10] = p[P_GEN_DEMAND]
        out[o + 11] = v_d
        out[o + 12] = v_q
        out[o + 13] = t_hss


_SIG = types.void(
    types.CPointer(types.float64),
    types.float64,
    types.CPointer(types.float64),
    types.CPointer(types.float64),
)


@cfunc(_SIG, cache=True)
def _rhs_cfunc(dy_ptr, t, y_ptr, p_ptr):  # pragma: no cover - runs inside the C++ solver
    n_state = int(p_ptr[P_NSTATE])
    n_par = int(p_ptr[P_NPAR])
    y = carray(y_ptr, (n_state,))
    p = carray(p_ptr, (n_par,))
    dy = carray(dy_ptr, (n_state,))
    evaluate(t, y, p, dy, dy[:0])


def rhs_address() -> int:
    """Address of the compiled right-hand side, ``void f(double* dy, double t, double* y, double* p)``."""
    return _rhs_cfunc.address


@njit(cache=True, nogil=True)
def evaluate_samples_into(
    t: np.ndarray, y: np.ndarray, p: np.ndarray, out: np.ndarray, by_state: np.ndarray, at: int
) -> None:
    """Write the kernel outputs of every sample (rows of ``y``) into the columns of ``out``, one
    row per output (:func:`epicycle.dynamics.layout.output_index` gives the row), and the states
    into the columns ``at …`` of ``by_state`` (one row per state: each state's samples contiguous;
    none when it has no columns, :func:`copy_by_state`). Releases the GIL, so that a thread can
    evaluate one segment while the solver integrates the next."""
    row = np.empty(out.shape[0])
    dy = np.empty(y.shape[1])
    for i in range(t.shape[0]):
        evaluate(t[i], y[i], p, dy, row)
        out[:, i] = row
    copy_by_state(y, t.shape[0], by_state, at)


def evaluate_samples(t: np.ndarray, y: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Kernel outputs for every sample (rows of ``y``), one row per output and one column per
    sample, so that each channel is contiguous: the ``PER_PLANET`` blocks, then the kernel scalars
    (:func:`epicycle.dynamics.layout.output_index` gives the row)."""
    out = np.empty((n_outputs(p), t.shape[0]))
    evaluate_samples_into(t, np.ascontiguousarray(y), p, out, np.empty((y.shape[1], 0)), 0)
    return out


def n_outputs(p: np.ndarray) -> int:
    """Number of kernel outputs (rows of :func:`evaluate_samples`) for the parameter vector ``p``."""
    return N_PER_PLANET * int(p[P_N]) + N_SCALARS


def rhs(t: float, y: np.ndarray, p: np.ndarray) -> np.ndarray:
    """The right-hand side as a Python callable (for tests and checks; slow per call)."""
    dy = np.empty_like(y)
    evaluate(t, np.ascontiguousarray(y, dtype=float), p, dy, dy[:0])
    return dy


@njit(cache=True, nogil=True)
def evaluate_held_into(
    t: np.ndarray,
    y: np.ndarray,
    p: np.ndarray,
    rows: np.ndarray,
    held: np.ndarray,
    per: int,
    out: np.ndarray,
    by_state: np.ndarray,
    at: int,
) -> None:
    """:func:`evaluate_samples_into` for a run whose discrete controller changes parameters every
    ``per`` samples: the parameters at ``rows`` are ``held[m]`` for samples ``m·per … (m + 1)·per − 1``
    (what each controller period was integrated with). ``p`` is not modified."""
    q = p.copy()
    row = np.empty(out.shape[0])
    dy = np.empty(y.shape[1])
    for i in range(t.shape[0]):
        if i % per == 0:
            m = i // per
            for r in range(rows.shape[0]):
                q[rows[r]] = held[m, r]
        evaluate(t[i], y[i], q, dy, row)
        out[:, i] = row
    copy_by_state(y, t.shape[0], by_state, at)


@njit(cache=True, nogil=True)
def copy_by_state(y: np.ndarray, n: int, by_state: np.ndarray, at: int) -> None:
    """``by_state[:, at:at + n] = y[:n].T`` (``by_state`` without columns: nothing), in blocks of
    256 samples that stay in the cache (a plain transposed copy wrote 35 pages per sample). The
    whole array and an offset, not a view: one compiled form whatever the segment."""
    if by_state.shape[1] == 0:
        return
    for b in range(0, n, 256):
        e = min(b + 256, n)
        for j in range(y.shape[1]):
            for i in range(b, e):
                by_state[j, at + i] = y[i, j]
