"""Defect models: where a defect sits, when it engages and what composite error it adds.

Two kinds exist now (configuration in :mod:`epicycle.config`):

* ``sinusoidal`` — a distributed composite error on one planet's meshes, the founding paper's
  eqs. (3)–(4): ``e = A·sin(order·φ + phase)`` with φ the mesh angle (2π per tooth passing);
* ``spall`` — a local loss of material on one tooth of the sun, a planet or the ring. While that
  tooth is in mesh the composite error rises by ``depth`` times a raised-cosine window of the
  configured angular width, relieving the mesh (the tooth surface is lower):
  ``e = depth·½·(1 + cos(2π·d/w))`` for ``|d| < w/2``, with d the tooth's distance from the contact
  in mesh periods and ``w = width_deg/360·Z`` the width in mesh periods.

Engagement follows the gears' **angles in the state**, so a speed fluctuation moves the defect with
it. With ``ψ_n`` the position of planet n and absolute angles θ:

* sun tooth k meets planet n when ``Z_s·(θ_s − θ_c − ψ_n)/2π ≡ −k (mod Z_s)``;
* ring tooth k meets planet n when ``Z_r·(θ_c + ψ_n − θ_r)/2π ≡ k (mod Z_r)``;
* planet tooth k meets the ring when ``c_n = Z_p·(θ_c + ψ_n − θ_n)/2π ≡ k (mod Z_p)`` and the sun half
  a planet revolution later or earlier, ``c_n + Z_p/2 ≡ k``: the two contacts are on opposite sides
  of the planet and on opposite flanks of its teeth, so a one-flank spall shows in one mesh only.

A sun defect therefore repeats at ``N·f_m/Z_s``, a planet defect at ``f_m/Z_p`` (one flank) or
``2·f_m/Z_p`` (both), a ring defect at ``N·f_c`` (physics-notes §6).
"""

from __future__ import annotations

import math

from numba import njit

TWO_PI = 2.0 * math.pi
SINUSOIDAL, SPALL = 0, 1
MESH_SUN, MESH_RING, MESH_BOTH = 0, 1, 2
GEAR_SUN, GEAR_PLANET, GEAR_RING = 0, 1, 2
ALL_PLANETS = -1
# one row per defect: kind, planet (or ALL_PLANETS), mesh code, gear, a, b, c, teeth
DEFECT_WIDTH = 8


def pack_defects(config) -> list[float]:
    """The defect table of the compiled kernel, ``DEFECT_WIDTH`` numbers per defect."""
    gs = config.gear_set
    teeth = {"sun": gs.sun_teeth, "planet": gs.planet_teeth, "ring": gs.ring_teeth}
    meshes = {"sun": MESH_SUN, "ring": MESH_RING, "both": MESH_BOTH}
    rows: list[float] = []
    for d in config.defects:
        if d.kind == "sinusoidal":
            rows += [
                SINUSOIDAL,
                d.planet - 1,
                meshes[d.mesh],
                GEAR_PLANET,
                d.amplitude,
                d.order,
                math.radians(d.phase_deg),
                gs.planet_teeth,
            ]
        else:
            z = teeth[d.gear]
            if d.gear == "planet":
                planet, mesh, gear = d.planet - 1, meshes[d.flank], GEAR_PLANET
            else:
                planet, mesh = ALL_PLANETS, (MESH_SUN if d.gear == "sun" else MESH_RING)
                gear = GEAR_SUN if d.gear == "sun" else GEAR_RING
            width = d.width_deg / 360.0 * z  # mesh periods
            rows += [SPALL, planet, mesh, gear, d.depth, width, d.tooth - 1, z]
    return rows


@njit(cache=True, inline="always")
def _wrap(x: float, period: float) -> float:
    """x mod period, in [−period/2, period/2)."""
    return x - period * math.floor(x / period + 0.5)


@njit(cache=True, inline="always")
def _window(d: float, width: float, rate: float) -> tuple[float, float]:
    """Raised-cosine bump of unit height and base ``width`` and its time derivative."""
    if abs(d) >= 0.5 * width:
        return 0.0, 0.0
    arg = TWO_PI * d / width
    return 0.5 * (1.0 + math.cos(arg)), -0.5 * math.sin(arg) * TWO_PI / width * rate


@njit(cache=True)
def defect_errors(
    table,
    offset: int,
    count: int,
    planet: int,
    ring: bool,
    cycle: float,
    gear_count: float,
    planet_count: float,
) -> tuple[float, float, float]:
    """Composite error the defects add to one mesh, and its partial derivatives.

    Parameters
    ----------
    table : ndarray
        The parameter vector holding the defect table at ``offset`` (``count`` rows).
    planet : int
        Planet index of the mesh, from 0.
    ring : bool
        The ring-planet mesh (else the sun-planet mesh).
    cycle : float
        The mesh cycle used for distributed errors (periods).
    gear_count : float
        Geometric tooth count of the sun (sun mesh) or ring (ring mesh) at this contact; it moves
        with ``cycle``.
    planet_count : float
        ``c_n`` of the planet.

    Returns
    -------
    e, de/dcycle, de/dc_n : float
        m, m per period, m per period. ``ė = de/dcycle·ṗ + de/dc_n·ċ_n``.
    """
    e = 0.0
    d_cycle = 0.0
    d_planet = 0.0
    mesh_code = MESH_RING if ring else MESH_SUN
    for i in range(count):
        b = offset + DEFECT_WIDTH * i
        kind = int(table[b])
        target = int(table[b + 1])
        if target != ALL_PLANETS and target != planet:
            continue
        mesh = int(table[b + 2])
        if mesh != MESH_BOTH and mesh != mesh_code:
            continue
        a, w, c = table[b + 4], table[b + 5], table[b + 6]
        if kind == SINUSOIDAL:
            arg = w * TWO_PI * cycle + c
            e += a * math.sin(arg)
            d_cycle += a * math.cos(arg) * w * TWO_PI
            continue
        gear, z = int(table[b + 3]), table[b + 7]
        if gear == GEAR_PLANET:
            shift = 0.0 if ring else 0.5 * z
            s, ds = _window(_wrap(planet_count + shift - c, z), w, 1.0)
            d_planet += a * ds
        elif gear == GEAR_SUN:
            s, ds = _window(_wrap(gear_count + c, z), w, 1.0)
            d_cycle += a * ds
        else:
            s, ds = _window(_wrap(gear_count - c, z), w, 1.0)
            d_cycle += a * ds
        e += a * s
    return e, d_cycle, d_planet
