"""Permanent-magnet synchronous generator behind a machine-side converter (``generator.kind = "pmsg"``).

The machine in the rotor (dq) frame, amplitude-invariant Park transform, *motor* reference
convention (the currents flow into the machine, so a generating machine has ``i_q < 0``)::

    L_d·di_d/dt = v_d − R_s·i_d + ω_e·L_q·i_q
    L_q·di_q/dt = v_q − R_s·i_q − ω_e·(L_d·i_d + ψ_m)
    T_e = 1.5·p·(ψ_m·i_q + (L_d − L_q)·i_d·i_q)

with ``ω_e = p·ω_g`` and ``ω_g = G·ω_out`` the generator speed (``G = generator.gear_ratio`` from the
stage's output member). ``T_e`` is the torque the magnets exert in the sense of rotation; the
generator's braking torque is ``T_g = −T_e`` (positive when generating, like the DC generator's
``generator_torque``), and the output member feels ``−G·T_g``.

The machine-side converter is an average-value voltage source (no switching) with PI current
control and decoupling feed-forward::

    v_d = k_p,d·(i_d* − i_d) + z_d − ω_e·L_q·i_q,        dz_d/dt = k_i,d·(i_d* − i_d)
    v_q = k_p,q·(i_q* − i_q) + z_q + ω_e·(L_d·i_d + ψ_m),  dz_q/dt = k_i,q·(i_q* − i_q)

The feed-forward cancels the speed-dependent coupling exactly, so each axis is ``L·di/dt = PI(e) −
R_s·i``; with the internal-model design ``k_p = α·L``, ``k_i = α·R_s`` the PI zero cancels the
winding's pole and the closed loop is ``i/i* = α/(s + α)`` on both axes, at any speed (α is
``generator.current_bandwidth``, rad/s). The references follow the torque demand ``T*`` (the
parameter ``generator_torque_demand``, N·m on the generator shaft, positive brakes): with
``id_strategy = "zero"`` ``i_d* = 0``, ``i_q* = −T*/(1.5·p·ψ_m)``; with ``"mtpa"`` the pair of least
current magnitude giving ``T_e = −T*`` (:func:`mtpa_currents`). The DC link is an ideal sink: it
takes the converter's output ``P_conv = −1.5·(v_d·i_d + v_q·i_q)`` whatever it is.

Power balance (what the energy ledger integrates, :mod:`epicycle.dynamics.ledger`)::

    T_g·ω_g = 1.5·R_s·(i_d² + i_q²) + d/dt[0.75·(L_d·i_d² + L_q·i_q²)] + P_conv

The stored magnetic energy is ``1.5 × (½·L_d·i_d² + ½·L_q·i_q²)``: the factor 1.5 of the
amplitude-invariant transform, as in the copper loss and the power.

Phase quantities come from the inverse Park transform (:func:`inverse_park`), amplitude-invariant:
a steady ``(i_d, i_q)`` gives phase currents of peak amplitude ``√(i_d² + i_q²)`` at
``f_e = p·ω_g/2π``. The electrical angle is ``θ_e = p·G·θ_out`` (the d axis on phase a at 0).

Examples
--------
The default machine (the ``nrel-5mw-pmsg`` preset's) at rated torque and speed:

>>> from epicycle.config import GeneratorConfig
>>> ss = steady_state(GeneratorConfig(kind="pmsg"), 122.90967, 43093.5)
>>> round(ss.i_q, 1), round(ss.voltage, 1), round(ss.copper_loss / 1e3, 1)
(-1498.9, 3266.0, 37.7)
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from epicycle.dynamics.layout import (
    GEN_DC,
    GEN_PMSG,
    P_GEN_DEMAND,
    P_HEADER,
    P_ID_MTPA,
    P_KI_D,
    P_KI_Q,
    P_KP_D,
    P_KP_Q,
    P_LD,
    P_LQ,
    P_POLES,
    P_PSI_M,
    P_RS,
)

#: Newton iterations of the MTPA references (quadratic convergence from the i_d = 0 guess).
MTPA_ITERATIONS = 12


@njit(cache=True, inline="always")
def mtpa_currents(t_e: float, poles: float, psi: float, dl: float):
    """``(i_d, i_q)`` of least magnitude giving the torque ``t_e`` (motor convention, N·m), for
    ``dl = L_q − L_d``: on the MTPA curve ``i_d = −2·dl·i_q²/(ψ + √(ψ² + 4·dl²·i_q²))`` (the
    rationalised ``ψ/(2·dl) − √(ψ²/(4·dl²) + i_q²)``, finite at ``dl = 0``), with ``i_q`` from the
    torque by Newton's method."""
    iq = t_e / (1.5 * poles * psi)
    i_d = 0.0
    for _ in range(MTPA_ITERATIONS):
        s = math.sqrt(psi * psi + 4.0 * dl * dl * iq * iq)
        i_d = -2.0 * dl * iq * iq / (psi + s)
        g = 1.5 * poles * iq * (psi - dl * i_d) - t_e
        ds = 4.0 * dl * dl * iq / s
        did = -2.0 * dl * (2.0 * iq * (psi + s) - iq * iq * ds) / ((psi + s) * (psi + s))
        dg = 1.5 * poles * (psi - dl * i_d - dl * iq * did)
        iq -= g / dg
    s = math.sqrt(psi * psi + 4.0 * dl * dl * iq * iq)
    return -2.0 * dl * iq * iq / (psi + s), iq


@njit(cache=True, inline="always")
def current_references(p, t_demand: float):
    """``(i_d*, i_q*)`` for the braking torque demand ``t_demand`` (N·m on the generator shaft)."""
    poles, psi = p[P_POLES], p[P_PSI_M]
    if p[P_ID_MTPA] > 0.5:
        return mtpa_currents(-t_demand, poles, psi, p[P_LQ] - p[P_LD])
    return 0.0, -t_demand / (1.5 * poles * psi)


@njit(cache=True, inline="always")
def pmsg_rates(p, w_out: float, ratio: float, i_d: float, i_q: float, z_d: float, z_q: float):
    """The PMSG's and its current controller's equations at one instant, at the generator speed
    ``ratio·w_out`` (``w_out`` the stage's output member and ``ratio`` G, or the generator's own
    speed and 1 behind a compliant high-speed shaft).

    Returns
    -------
    tuple
        ``di_d/dt``, ``di_q/dt``, ``dz_d/dt``, ``dz_q/dt``; the braking torque ``T_g`` on the
        generator shaft (N·m); ``v_d``, ``v_q`` (V); the copper loss and the converter output (W).
    """
    poles, r_s, l_d, l_q, psi = p[P_POLES], p[P_RS], p[P_LD], p[P_LQ], p[P_PSI_M]
    w_e = poles * ratio * w_out
    id_ref, iq_ref = current_references(p, p[P_GEN_DEMAND])
    e_d = id_ref - i_d
    e_q = iq_ref - i_q
    flux_d = l_d * i_d + psi
    v_d = p[P_KP_D] * e_d + z_d - w_e * l_q * i_q
    v_q = p[P_KP_Q] * e_q + z_q + w_e * flux_d
    d_id = (v_d - r_s * i_d + w_e * l_q * i_q) / l_d
    d_iq = (v_q - r_s * i_q - w_e * flux_d) / l_q
    t_e = 1.5 * poles * (psi * i_q + (l_d - l_q) * i_d * i_q)
    pw_cu = 1.5 * r_s * (i_d * i_d + i_q * i_q)
    pw_conv = -1.5 * (v_d * i_d + v_q * i_q)
    return d_id, d_iq, p[P_KI_D] * e_d, p[P_KI_Q] * e_q, -t_e, v_d, v_q, pw_cu, pw_conv


# ---------------------------------------------------------------------- Python side


def current_gains(gen) -> tuple[float, float, float, float]:
    """``(k_p,d, k_p,q, k_i,d, k_i,q)`` of the current controller: ``α·L_d``, ``α·L_q``,
    ``α·R_s`` twice (internal-model design, ``i/i* = α/(s + α)``), or the configured overrides."""
    a = gen.current_bandwidth
    kp_d = gen.current_kp if gen.current_kp is not None else a * gen.d_inductance
    kp_q = gen.current_kp if gen.current_kp is not None else a * gen.q_inductance
    ki = gen.current_ki if gen.current_ki is not None else a * gen.stator_resistance
    return kp_d, kp_q, ki, ki


def pmsg_header(gen) -> dict[str, float]:
    """The PMSG's entries of the kernel's parameter vector (every kind gets them; a DC generator
    has ``generator_kind = 0`` and the rest unused)."""
    kp_d, kp_q, ki_d, ki_q = current_gains(gen)
    return {
        "generator_kind": GEN_PMSG if (gen.enabled and gen.kind == "pmsg") else GEN_DC,
        "pole_pairs": gen.pole_pairs,
        "stator_resistance": gen.stator_resistance,
        "d_inductance": gen.d_inductance,
        "q_inductance": gen.q_inductance,
        "flux_linkage": gen.flux_linkage,
        "current_kp_d": kp_d,
        "current_kp_q": kp_q,
        "current_ki_d": ki_d,
        "current_ki_q": ki_q,
        "id_strategy": gen.id_strategy == "mtpa",
        "generator_gear_ratio": gen.gear_ratio,
        "generator_torque_demand": gen.torque_demand,
    }


@dataclass(frozen=True)
class PmsgSteadyState:
    """The converter-controlled machine at constant speed and torque demand (SI, motor convention
    for currents and voltages; the integrators hold ``R_s·i``)."""

    i_d: float
    i_q: float
    v_d: float
    v_q: float
    torque: float  # braking torque on the generator shaft, N·m
    copper_loss: float  # W
    converter_output: float  # W

    @property
    def current(self) -> float:
        """Peak phase current √(i_d² + i_q²), A."""
        return math.hypot(self.i_d, self.i_q)

    @property
    def voltage(self) -> float:
        """Peak phase voltage √(v_d² + v_q²), V."""
        return math.hypot(self.v_d, self.v_q)


def steady_state(gen, generator_speed: float, torque_demand: float) -> PmsgSteadyState:
    """The controller's fixed point: the currents at their references, ``di/dt = 0`` in the dq
    equations (the voltages follow), at ``generator_speed`` (rad/s) and ``torque_demand`` (N·m)."""
    p = np.zeros(P_HEADER)
    p[P_POLES], p[P_PSI_M] = gen.pole_pairs, gen.flux_linkage
    p[P_LD], p[P_LQ] = gen.d_inductance, gen.q_inductance
    p[P_ID_MTPA] = gen.id_strategy == "mtpa"
    i_d, i_q = (float(x) for x in current_references.py_func(p, torque_demand))
    w_e = gen.pole_pairs * generator_speed
    r = gen.stator_resistance
    v_d = r * i_d - w_e * gen.q_inductance * i_q
    v_q = r * i_q + w_e * (gen.d_inductance * i_d + gen.flux_linkage)
    t_e = 1.5 * gen.pole_pairs * (gen.flux_linkage * i_q + (gen.d_inductance - gen.q_inductance) * i_d * i_q)
    return PmsgSteadyState(
        i_d=i_d,
        i_q=i_q,
        v_d=v_d,
        v_q=v_q,
        torque=-t_e,
        copper_loss=1.5 * r * (i_d * i_d + i_q * i_q),
        converter_output=-1.5 * (v_d * i_d + v_q * i_q),
    )


def inverse_park(d: np.ndarray, q: np.ndarray, theta: np.ndarray) -> tuple[np.ndarray, ...]:
    """Phase a, b, c quantities from rotor-frame ``d``, ``q`` at electrical angle ``theta``
    (amplitude-invariant: ``x_a = d·cos θ − q·sin θ``, b and c at ``θ ∓ 2π/3``).

    Examples
    --------
    >>> a, b, c = inverse_park(np.array([0.0]), np.array([2.0]), np.array([np.pi / 2]))
    >>> round(float(a[0]), 12), bool(abs(a[0] + b[0] + c[0]) < 1e-15)
    (-2.0, True)
    """
    shift = 2.0 * math.pi / 3.0
    out = tuple(d * np.cos(theta - k) - q * np.sin(theta - k) for k in (0.0, shift, -shift))
    return out  # type: ignore[return-value]


def pmsg_channels(model, coords: dict[str, np.ndarray], i_d, i_q, v_d, v_q, demand) -> dict[str, np.ndarray]:
    """The PMSG's output channels from the states and kernel outputs of a run: dq and phase
    currents and voltages, the electrical angle (unwrapped, rad), the generator's speed (rad/s)
    and the torque demand (N·m). Behind a compliant high-speed shaft the generator's own angle
    and speed (``coords["generator_angle"]``, ``coords["generator_speed"]``)."""
    out_member = "sun" if model.drive_carrier else "carrier"
    ratio = model.parameter("generator_gear_ratio")
    poles = model.parameter("pole_pairs")
    if "generator_angle" in coords:  # a compliant high-speed shaft
        theta = poles * coords["generator_angle"]
        speed = coords["generator_speed"]
    else:
        theta = poles * ratio * coords[f"{out_member}_angle"]
        speed = ratio * coords[f"{out_member}_speed"]
    ch = {"stator_current_d": i_d, "stator_current_q": i_q, "stator_voltage_d": v_d, "stator_voltage_q": v_q}
    for prefix, (d, q) in (("stator_current", (i_d, i_q)), ("stator_voltage", (v_d, v_q))):
        for phase, x in zip("abc", inverse_park(d, q, theta), strict=True):
            ch[f"{prefix}_{phase}"] = x
    ch["electrical_angle"] = theta
    ch["generator_speed"] = speed
    ch["generator_torque_demand"] = demand
    return ch
