"""A wind turbine's shafts outside the compiled kernel: their parameters and their linear model.

The low-speed shaft (``drivetrain.shaft_stiffness``, ``shaft_damping``) joins the rotor to the
carrier; an optional compliant high-speed shaft (``drivetrain.hss_stiffness``, ``hss_damping``, on
the generator shaft) joins the stage's output member, through the rest of the gearbox's ratio
``G = generator.gear_ratio``, to the generator rotor (:mod:`epicycle.dynamics.drivetrain` has their
equations). Here: the kernel's parameter entries of a turbine (:func:`turbine_parameters`), the
generator's own inertia (:func:`generator_shaft_inertia`), the shafts' terms of the linear matrices
(:func:`add_shaft_terms`) and their shares of a mode's strain energy (:func:`shaft_energies`).

In the translational coordinates of the linear model the rotor is ``u_R = r_c·θ_R`` and the
generator ``u_g = r_out·θ_g/G`` (its angle cast to the output member, radius ``r_out``), so that the
high-speed shaft's twist on the generator side is ``φ_h = G·θ_out − θ_g = G·(u_out − u_g)/r_out``:
its stiffness is ``k_h·G²/r_out²`` between ``u_out`` and ``u_g`` and the generator's mass
``J_g·G²/r_out²``.
"""

from __future__ import annotations

import numpy as np

from epicycle.dynamics.layout import LinearLayout
from epicycle.rotor.aero import pack_table

_HSS = ("hss_on", "hss_stiffness", "hss_damping", "generator_shaft_inertia")
_SPRING = np.array([[1.0, -1.0], [-1.0, 1.0]])  # a spring between two coordinates, per unit stiffness


def _output_member(model, q: LinearLayout) -> tuple[int, float]:
    """The stage's output member (the sun when the carrier drives, else the carrier): its
    coordinate and radius."""
    return (q.sun, model.geometry.r_bs) if model.drive_carrier else (q.carrier, model.geometry.r_c)


def generator_shaft_inertia(config, turbine) -> float:
    """The generator rotor's inertia about its own shaft, kg·m²: the turbine's (ElastoDyn
    ``GenIner`` or ``drivetrain.generator_inertia``) plus a PMSG's ``generator.inertia``."""
    gen = config.generator
    return turbine.generator_inertia + (gen.inertia if gen.enabled and gen.kind == "pmsg" else 0.0)


def turbine_parameters(config, inputs, turbine, offset: int) -> tuple[np.ndarray, dict]:
    """The tables (Cq, then the wind series) and header entries of a turbine placed at
    ``offset``; none (and ``turbine_on = 0``, ``hss_on = 0``) without a ``[rotor]``."""
    names = ("rotor_inertia", "shaft_stiffness", "shaft_damping", "air_density", "modulation_3p")
    if turbine is None:  # generator_gear_ratio and the torque demand are the generator's (pmsg_header)
        header = dict.fromkeys(names, 0.0) | {"rotor_radius": 0.0}
        zeros = ("turbine_on", "pitch_angle", "offset_cq", "offset_wind", "n_wind", *_HSS)
        return np.empty(0), header | dict.fromkeys(zeros, 0.0)
    data = inputs.turbine
    wind = inputs.wind_series
    if wind is None:  # steady wind at the mean speed (a generated or given series replaces it)
        wind = (np.array([0.0, 1.0]), np.full(2, float(config.wind.mean_speed or 1.0)))
    cq = pack_table(data.tsr, data.pitch, data.cq)
    header = {name: getattr(turbine, name) for name in names}
    hss = turbine.hss_stiffness is not None
    header |= {
        "turbine_on": 1.0,
        "rotor_radius": turbine.radius,
        "generator_gear_ratio": turbine.gear_ratio,
        "pitch_angle": 0.0,
        "generator_torque_demand": 0.0,
        "offset_cq": offset,
        "offset_wind": offset + cq.size,
        "n_wind": wind[0].size,
        "hss_on": float(hss),
        "hss_stiffness": turbine.hss_stiffness if hss else 0.0,
        "hss_damping": turbine.hss_damping if hss else 0.0,
        "generator_shaft_inertia": generator_shaft_inertia(config, turbine) if hss else 0.0,
    }
    return np.concatenate([cq, wind[0], wind[1]]), header


def add_shaft_terms(config, model, q: LinearLayout, mass: np.ndarray, K: np.ndarray, C: np.ndarray) -> None:
    """Add the turbine's rotor, low-speed shaft and (when compliant) high-speed shaft and generator
    to the diagonal ``mass`` and to ``K``, ``C`` of the linear model, in place."""
    g, tv = model.geometry, model.turbine
    # the low-speed shaft between u_R and u_c, both r_c·θ
    mass[q.rotor] = tv.rotor_inertia / g.r_c**2
    shaft = _SPRING / g.r_c**2
    ends = np.ix_([q.carrier, q.rotor], [q.carrier, q.rotor])
    K[ends] += tv.shaft_stiffness * shaft
    C[ends] += tv.shaft_damping * shaft
    if q.generator is None:
        return
    out, r_out = _output_member(model, q)
    scale = tv.gear_ratio**2 / r_out**2
    mass[q.generator] = generator_shaft_inertia(config, tv) * scale
    ends = np.ix_([out, q.generator], [out, q.generator])
    K[ends] += tv.hss_stiffness * scale * _SPRING
    C[ends] += tv.hss_damping * scale * _SPRING


def shaft_energies(model, q: LinearLayout, phi: np.ndarray, total: float) -> dict[str, float]:
    """The shafts' shares of the strain energy ``total = φᵀ·K·φ`` of the mode shape ``phi``
    (``k·twist²/total`` for each shaft; zero when ``total`` is not positive)."""
    g, tv = model.geometry, model.turbine
    if total <= 0:
        return {"low_speed_shaft": 0.0} | ({"high_speed_shaft": 0.0} if q.generator is not None else {})
    twist = (phi[q.rotor] - phi[q.carrier]) / g.r_c
    out = {"low_speed_shaft": float(tv.shaft_stiffness * twist**2 / total)}
    if q.generator is not None:
        o, r_out = _output_member(model, q)
        twist_h = tv.gear_ratio * (phi[o] - phi[q.generator]) / r_out
        out["high_speed_shaft"] = float(tv.hss_stiffness * twist_h**2 / total)
    return out
