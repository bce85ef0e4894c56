"""Where the mesh stiffness's own variation can pump a mode: the principal parametric resonances.

A mesh whose stiffness varies at the mesh frequency ``f_m`` is a parametric excitation: besides
the forced resonances of the Campbell diagram (``l·f_m = f_n``, :meth:`ModalResult.campbell`), a
lightly damped mode ``f_n`` is *unstable* — its oscillation grows exponentially out of any
disturbance — in a narrow band of speeds about ``l·f_m = 2·f_n`` (the principal instability zone
of Mathieu's equation, harmonic ``l`` of the stiffness wave). It is excited when the harmonic
reaches the mode: the harmonics whose sum over the planets does not cancel (``l·Z_s ≡ 0 mod N``
for sequentially phased planets, every harmonic in phase) for the rotational modes, the others
for the planet modes — the rule of the Campbell diagram. At the zone's centre

    f_m = 2·f_n / l,    carrier speed  ω_c = 2π·f_m / Z_r = 4π·f_n / (l·Z_r)

(the mesh frequency relative to a fixed ring is ``Z_r·f_c``). The zone's width grows with the
harmonic's share of the stiffness in the mode and shrinks with its damping (the mode is unstable
where that share exceeds about ``4ζ``); it is not computed here (only the centre is).

Example: ``nrel-5mw-pmsg`` (the rotor rigid on the carrier) has a rotational mode at 12.41 Hz,
``ζ = 0.0016``, the generator's inertia (``GenIner·G²``) against the meshes; with ``Z_s = 19``,
``N = 3`` the harmonics reaching it are 3 and 6, and harmonic 3 pumps it at
``ω_c = 4π·12.41/(3·56) = 0.928 rad/s`` (docs/wind-turbine.md, tests/test_parametric.py).

Examples
--------
>>> from epicycle.config import load_preset
>>> from epicycle.dynamics.modal import modes
>>> res = parametric_resonances(modes(load_preset("nrel-5mw-pmsg")), harmonics=3)
>>> [(r.harmonic, round(r.frequency_hz, 2), round(r.carrier_speed, 3)) for r in res]
[(3, 12.41, 0.928)]
"""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ["ParametricResonance", "parametric_resonances", "resonances_between"]


@dataclass(frozen=True)
class ParametricResonance:
    """The centre of a principal parametric instability zone: harmonic ``harmonic`` of the mesh
    stiffness at twice the mode's frequency."""

    harmonic: int
    mode_group: int
    type: str
    frequency_hz: float
    damping_ratio: float
    mesh_hz: float  # the mesh frequency at the centre, 2·f_n/l
    carrier_speed: float  # rad/s, relative to the (fixed) ring

    @property
    def carrier_order(self) -> float:
        """The excitation's carrier order ``l·Z_r``: carrier speed = 2·f_n·2π / order."""
        return 4 * math.pi * self.frequency_hz / self.carrier_speed


def parametric_resonances(modal, harmonics: int = 6, max_damping: float = 0.05) -> list[ParametricResonance]:
    """The principal parametric resonances ``l·f_m = 2·f_n`` of the modes of ``modal``
    (a :class:`epicycle.dynamics.modal.ModalResult`) that harmonic ``l ≤ harmonics`` of the mesh
    stiffness reaches, for modes with a damping ratio up to ``max_damping`` (a more damped mode
    needs more than the stiffness varies), ordered by carrier speed.

    Parameters
    ----------
    modal : ModalResult
    harmonics : int
        Highest harmonic of the mesh stiffness considered.
    max_damping : float
        Modes more damped than this are left out.

    Returns
    -------
    list of ParametricResonance
    """
    from epicycle.gears.kinematics import rotational_harmonics

    config = modal.config
    gs = config.gear_set
    if config.mesh.phasing == "in_phase":  # every harmonic reaches the rotational modes
        reaching = set(range(1, harmonics + 1))
    else:
        reaching = set(rotational_harmonics(gs.sun_teeth, gs.n_planets, harmonics))
    out = []
    for m in modal.groups():
        if m.type == "rigid body" or not m.damping_ratio <= max_damping:
            continue
        for h in range(1, harmonics + 1):
            if (h in reaching) != (m.type == "rotational"):
                continue
            f_m = 2 * m.frequency_hz / h
            out.append(
                ParametricResonance(
                    h,
                    m.group,
                    m.type,
                    m.frequency_hz,
                    m.damping_ratio,
                    f_m,
                    2 * math.pi * f_m / gs.ring_teeth,
                )
            )
    return sorted(out, key=lambda r: r.carrier_speed)


def resonances_between(
    config, low: float, high: float, max_damping: float = 0.01
) -> list[ParametricResonance]:
    """The principal parametric resonances of ``config``'s lightly damped modes (``ζ ≤
    max_damping``: the ones a mesh stiffness varying by tens of per cent destabilises) whose
    centre lies between the carrier speeds ``low`` and ``high`` (rad/s)."""
    from epicycle.dynamics.modal import modes

    zones = parametric_resonances(modes(config), max_damping=max_damping)
    return [z for z in zones if low <= z.carrier_speed <= high]
