"""The wind turbine's drivetrain in the compiled kernel: rotor, low-speed shaft, ideal generator.

With ``turbine_on`` (a configuration with a ``[rotor]``) the rotor, inertia ``J_R``, sits on a
torsional spring-damper low-speed shaft (``k``, ``c``) to the planet carrier:

    J_R·ω̇_R = Q_aero − T_lss,       T_lss = k·φ + c·(ω_R − ω_c),      φ̇ = ω_R − ω_c,

and ``T_lss`` drives the carrier. The state holds the twist φ = θ_R − θ_c itself (not θ_R,
which grows without bound: the difference of two large angles would lose the twist's digits).
The aerodynamic torque is ``Q = ½·ρ·π·R³·Cq(λ, β)·v²·(1 + a·cos 3θ_R)``
(:mod:`epicycle.rotor.aero`) with the rotor-effective wind ``v(t)`` (a time table), the held
blade pitch ``β`` (``pitch_angle``) and the tip-speed ratio ``λ = ω_R·R/v``. The generator is an
ideal torque follower: its shaft torque is ``generator_torque_demand`` (N·m on the generator
shaft), acting on the stage's output member through the ratio ``G = generator_gear_ratio``
(``−G·T_demand``); its shaft power ``T_demand·G·ω_out`` is the ledger's ``generator_output``.
The discrete controller (:mod:`epicycle.dynamics.turbine`) writes the demand and the pitch into
the parameter vector between integration chunks.

A compliant high-speed shaft (``hss_on``, ``drivetrain.hss_stiffness``; :func:`hss_rates`) makes the
generator rotor, inertia ``J_g`` on the generator shaft, its own degree of freedom behind the ratio:

    J_g·ω̇_g = T_hss − T_g,      T_hss = k_h·φ_h + c_h·(G·ω_out − ω_g),      φ̇_h = G·ω_out − ω_g,

with the generator's braking torque ``T_g`` (the ideal generator's demand, or the PMSG's
``−T_e`` at its own speed ω_g) on the generator, ``−G·T_hss`` on the stage's output member (whose
mass then holds no generator inertia); the state holds the twist φ_h = G·θ_out − θ_g (on the
generator side) and ω_g. Its damping loss ``c_h·(G·ω_out − ω_g)²`` is integrated with the state,
its spring energy ``½·k_h·φ_h²`` and the generator's ``½·J_g·ω_g²`` are stored energy.
"""

from __future__ import annotations

import math

from numba import njit

from epicycle.dynamics.layout import (
    P_C_HSS,
    P_C_LSS,
    P_GEN_DEMAND,
    P_GEN_KIND,
    P_GEN_RATIO,
    P_HSS_ON,
    P_JG,
    P_JR,
    P_K_HSS,
    P_K_LSS,
    P_MOD_3P,
    P_NWIND,
    P_OFF_CQ,
    P_OFF_WIND,
    P_PITCH,
    P_RHO,
    P_ROTOR_R,
    P_TURBINE_ON,
)
from epicycle.gears.defects import time_table
from epicycle.rotor.aero import aero_torque, table_value, tip_speed_ratio


@njit(cache=True, inline="always")
def drivetrain_rates(p, t: float, y, dy, ir: int, th_c: float, w_c: float, w_out: float):
    """Rotor and shaft rates into ``dy[ir], dy[ir + 1]``; returns the torque on the carrier
    (``T_lss``), the torque on the output member (``−G·T_demand``), the aerodynamic power, the
    shaft damping power, the generator's shaft power, ``Q_aero``, the wind speed, and the stored
    energy of the rotor and the shaft (J). All zero without a turbine."""
    if p[P_TURBINE_ON] < 0.5:
        dy[ir] = 0.0
        dy[ir + 1] = 0.0
        return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    twist, w_r = y[ir], y[ir + 1]
    th_r = twist + th_c
    radius = p[P_ROTOR_R]
    wind = time_table(p, int(p[P_OFF_WIND]), int(p[P_NWIND]), t)[0]
    lam = tip_speed_ratio(w_r, radius, wind)
    cq = table_value(p, int(p[P_OFF_CQ]), lam, p[P_PITCH])
    q_aero = aero_torque(p[P_RHO], radius, cq, wind)
    if p[P_MOD_3P] != 0.0:
        q_aero *= 1.0 + p[P_MOD_3P] * math.cos(3.0 * th_r)
    slip = w_r - w_c
    t_lss = p[P_K_LSS] * twist + p[P_C_LSS] * slip
    dy[ir] = slip
    dy[ir + 1] = (q_aero - t_lss) / p[P_JR]
    # the ideal generator; a PMSG (pmsg.pmsg_rates) produces its own torque, and behind a compliant
    # high-speed shaft the generator's torque acts on the generator (hss_rates)
    t_gen = 0.0 if (p[P_GEN_KIND] > 0.5 or p[P_HSS_ON] > 0.5) else p[P_GEN_DEMAND] * p[P_GEN_RATIO]
    stored = 0.5 * p[P_JR] * w_r * w_r + 0.5 * p[P_K_LSS] * twist * twist
    return t_lss, -t_gen, q_aero * w_r, p[P_C_LSS] * slip * slip, t_gen * w_out, q_aero, wind, stored


@njit(cache=True, inline="always")
def hss_rates(p, y, dy, ih: int, w_out: float, t_brake: float):
    """A compliant high-speed shaft's rates into ``dy[ih … ih + 2]`` (twist, generator speed,
    damping loss), the generator's braking torque ``t_brake`` (N·m on the generator shaft) acting
    on the generator; returns the torque on the stage's output member (``−G·T_hss``), ``T_hss``
    and the stored energy of the generator and the shaft (J)."""
    ratio = p[P_GEN_RATIO]
    twist, w_g = y[ih], y[ih + 1]
    slip = ratio * w_out - w_g
    t_hss = p[P_K_HSS] * twist + p[P_C_HSS] * slip
    dy[ih] = slip
    dy[ih + 1] = (t_hss - t_brake) / p[P_JG]
    dy[ih + 2] = p[P_C_HSS] * slip * slip
    stored = 0.5 * p[P_JG] * w_g * w_g + 0.5 * p[P_K_HSS] * twist * twist
    return -ratio * t_hss, t_hss, stored
