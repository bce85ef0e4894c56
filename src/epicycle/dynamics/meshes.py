"""The gear meshes in the compiled kernel: stiffness, transmission error, contact force and powers.

A mesh's deflection along the line of action is ``δ = x − e`` with ``x`` the members' relative
displacement (``x_s + x_n`` on a sun mesh, ``x_r − x_n`` on a ring mesh; physics-notes §2) and
``e`` the composite error the defects put on it. The force derives from ``V = ½·k(φ)·δ²``: what
follows the gears' angles (local defects always; the mesh cycle itself with
``model.mesh_phase = "angle"``) acts back on the rotations through ``∂V/∂φ`` (the *reactions*);
what is prescribed in time does work on the system instead (the excitation powers of the energy
ledger).

:func:`planet_meshes` runs over the planets once per evaluation: one call, not one per mesh (a
function called per mesh, returning its ten results, made the right-hand side 25 % slower).
"""

from __future__ import annotations

import math

from numba import njit

from epicycle.dynamics.layout import (
    I_XP,
    P_BACKLASH,
    P_CR,
    P_CS,
    P_DR,
    P_DS,
    P_DUTY_R,
    P_DUTY_S,
    P_FLANK,
    P_GAMMA_RS,
    P_KMODEL,
    P_KPHASE,
    P_KR,
    P_KS,
    P_KVAR,
    P_MP,
    P_NDEF,
    P_OFF_DEF,
    P_OFF_GR,
    P_OFF_GS,
    P_OFF_PSI,
    P_RBP,
    P_RBR,
    P_RBS,
    P_RC,
    P_SEPARATION,
    P_WIDTH,
    P_ZP,
    P_ZR,
    P_ZS,
)
from epicycle.gears.defects import defect_errors
from epicycle.gears.stiffness import TWO_PI, contact, stiffness


@njit(cache=True, inline="always")
def planet_meshes(p, y, dy, out, t, n, th_c, w_c, th_s, th_r, x_s, v_s, x_r, v_r, cycles, time_phase):
    """Forces and power flows of every planet's sun and ring mesh.

    Parameters
    ----------
    p, y, dy, out : ndarray
        Parameter vector, state, derivative (each planet's acceleration ``(f_r − f_s + reaction)/m_p``
        is written, before the carrier term), outputs (written when non-empty).
    t : float
        Time, s.
    n : int
        Number of planets.
    th_c, w_c, th_s, th_r : float
        Absolute carrier, sun and ring angles (rad) and carrier speed (rad/s).
    x_s, v_s, x_r, v_r : float
        Sun and ring deviations from rigid rotation and their rates (m, m/s).
    cycles : tuple of float
        Planet 1's sun and ring mesh cycles and their rates, and the rates of the sun's and ring's
        tooth counts: ``(cycle_s, rate_s, rate_gs, cycle_r, rate_r, rate_gr)``.
    time_phase : bool
        The mesh cycle is prescribed in time.

    Returns
    -------
    tuple
        Generalised forces on u_c, u_s, u_r (N); damping power, work rates of errors and of
        stiffness prescribed in time (W); elastic energy and planets' kinetic energy (J).
    """
    rc, rbs, rbp, rbr, cr = p[P_RC], p[P_RBS], p[P_RBP], p[P_RBR], p[P_CR]
    cs, mp = p[P_CS], p[P_MP]
    zs, zr, zp = p[P_ZS], p[P_ZR], p[P_ZP]
    cyc_s, rate_s, rate_gs, cyc_r, rate_r, rate_gr = cycles
    kmodel, kvar, kphase, width = int(p[P_KMODEL]), p[P_KVAR], p[P_KPHASE], p[P_WIDTH]
    flank, separation, backlash = p[P_FLANK], p[P_SEPARATION] > 0.5, p[P_BACKLASH]
    off_def, n_def = int(p[P_OFF_DEF]), int(p[P_NDEF])
    off_gs, off_gr, off_psi = int(p[P_OFF_GS]), int(p[P_OFF_GR]), int(p[P_OFF_PSI])
    record = out.shape[0] > 0
    ud_c = rc * w_c
    f_c = f_s = f_r = 0.0
    pw_damp = pw_te = pw_par = elastic = kinetic = 0.0
    for j in range(n):
        x_n, v_n = y[I_XP + j], y[I_XP + n + j]
        psi = p[off_psi + j]
        th_n = (x_n - cr * rc * th_c) / rbp
        w_n = (v_n - cr * ud_c) / rbp
        # geometric tooth counts at planet j's contacts (epicycle.gears.defects)
        count_s = zs * (th_s - th_c - psi) / TWO_PI
        count_r = zr * (th_c + psi - th_r) / TWO_PI
        count_p = zp * (th_c + psi - th_n) / TWO_PI
        rate_p = zp * (w_c - w_n) / TWO_PI
        # the assembled planet's teeth: each meets its sun (ring) mesh at the same phase of that
        # mesh's cycle on every planet (epicycle.gears.geometry.planet_tooth_offsets)
        off_r = p[off_gr + j] - zp * psi / TWO_PI
        off_r -= math.floor(off_r + 0.5)
        off_s = -p[off_gs + j] - zp * psi / TWO_PI - off_r
        off_s = off_r + off_s - math.floor(off_s + 0.5)
        fn_extra = 0.0  # reaction of the mesh geometry on the planet's rotation
        for ring in (False, True):
            if ring:
                cyc, rate, count, rate_g = cyc_r + p[off_gr + j] - p[P_GAMMA_RS], rate_r, count_r, rate_gr
                x, v, k_mean, damping, duty = x_r - x_n, v_r - v_n, p[P_KR], p[P_DR], p[P_DUTY_R]
            else:
                cyc, rate, count, rate_g = cyc_s - p[off_gs + j], rate_s, count_s, rate_gs
                x, v, k_mean, damping, duty = x_s + x_n, v_s + v_n, p[P_KS], p[P_DS], p[P_DUTY_S]
            k, dk = stiffness(cyc, 1.0, k_mean, kmodel, kvar, kphase, duty, width)
            e, de_c, de_g, de_p, de_t, ls, ls_g, ls_p = defect_errors(
                p, off_def, n_def, j, ring, cyc, count, count_p + (off_r if ring else off_s), t
            )
            dk_c = dk * (1.0 - ls)  # ∂k/∂cycle, ∂k/∂count and ∂k/∂c_n with the defects' loss
            dk_g = -k * ls_g
            dk_p = -k * ls_p
            k = k * (1.0 - ls)
            d = x - e
            dd = v - (de_c * rate + de_g * rate_g + de_p * rate_p + de_t)
            force, d_eff, f_damp, on = contact(d, dd, k, damping, flank, separation, backlash)
            if on:
                pw_damp += f_damp * dd
                half_dd = 0.5 * d_eff * d_eff
                elastic += k * half_dd
                pw_te -= force * de_t  # what is prescribed in time does work on the system ...
                # ... what follows the angles acts back on them: ∂V/∂(count), ∂V/∂(c_n)
                g_count = force * de_g - dk_g * half_dd
                g_p = force * de_p - dk_p * half_dd
                g_cyc = force * de_c - dk_c * half_dd
                if time_phase:
                    pw_te -= force * de_c * rate
                    pw_par += dk_c * rate * half_dd
                else:  # the cycle follows the angles as the tooth count does
                    g_count += g_cyc
                fn_extra -= g_p * zp / (TWO_PI * rbp)
                if ring:
                    f_c += (zr * g_count + zp * g_p) / (TWO_PI * rc)
                    f_r -= g_count * zr / (TWO_PI * rbr)
                else:
                    f_s += g_count * zs / (TWO_PI * rbs)
                    f_c += (zp * g_p - zs * g_count) / (TWO_PI * rc)
            if ring:
                f_c += cr * force
                f_r -= force
                fr = force
            else:
                f_c += cs * force
                f_s -= force
                fs = force
            if record:
                b = 1 if ring else 0
                out[b * n + j] = d
                out[(2 + b) * n + j] = force
                out[(4 + b) * n + j] = k
                out[(6 + b) * n + j] = e
        dy[I_XP + n + j] = (fr - fs + fn_extra) / mp  # physical acceleration; c_r·ü_c added by the caller
        ud_n = v_n - cr * ud_c
        kinetic += 0.5 * mp * ud_n * ud_n
    return f_c, f_s, f_r, pw_damp, pw_te, pw_par, elastic, kinetic
