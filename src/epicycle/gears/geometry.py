"""Gear geometry of a planetary stage: base radii, operating pressure angles, contact ratios, checks.

Conventions (physics-notes §1–2): base radius ``r_b = m·z·cos α₀/2`` for every gear (the ring's is
that of its internal teeth); the carrier radius is the operating centre distance ``a_w``; the
operating pressure angles satisfy ``a_w·cos α_sp = r_bs + r_bp`` and ``a_w·cos α_rp = r_br − r_bp``,
so the kinematic ratio of the model is exactly ``1 + Z_r/Z_s``.

Examples
--------
NREL 5 MW stage 1 (Nejad et al. 2016): 19/17/56 teeth, 45 mm module, 20°, a_w = 863 mm.

>>> import math
>>> from epicycle.config import load_preset
>>> g = derive_geometry(load_preset("nrel-5mw").gear_set)
>>> round(math.degrees(g.alpha_sun), 2), round(math.degrees(g.alpha_ring), 2)
(28.12, 17.16)
>>> round(g.ratio, 6) == round(1 + 56 / 19, 6)
True
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

import numpy as np


class GearSetLike(Protocol):
    """The numbers of a gear set these functions read (a configuration's ``gear_set`` has them).

    Lengths in metres, angles in degrees as the field names say; ``None`` where a value is not
    stated.
    """

    sun_teeth: int
    planet_teeth: int
    ring_teeth: int
    n_planets: int
    planet_positions_deg: tuple[float, ...] | None
    pressure_angle_deg: float
    centre_distance: float | None
    profile_shifted: bool
    sun_mesh_pressure_angle_deg: float | None
    ring_mesh_pressure_angle_deg: float | None
    sun_pitch_radius: float | None
    planet_pitch_radius: float | None
    carrier_radius: float | None

    @property
    def effective_module(self) -> float: ...

_TOL = 1e-6  # relative tolerance of the geometry identities


@dataclass(frozen=True)
class Geometry:
    """Radii and angles the torsional model uses (all SI, angles in radians).

    ``ratio`` is the kinematic ratio implied by these radii, ``θ_s/θ_c = 1 + r_br/r_bs`` with the
    ring fixed; it equals ``1 + Z_r/Z_s`` unless the paper's literal radii are used.
    """

    r_bs: float
    r_bp: float
    r_br: float
    r_c: float
    alpha_sun: float
    alpha_ring: float
    psi: tuple[float, ...]
    literal: bool = False

    @property
    def ratio(self) -> float:
        """Speed ratio ω_s/ω_c of the model (ring fixed), from the null vector of K."""
        return (math.cos(self.alpha_sun) + math.cos(self.alpha_ring)) * self.r_c / self.r_bs

    @property
    def planet_ratio(self) -> float:
        """Absolute planet speed over carrier speed, ω_p/ω_c (negative: it turns backwards)."""
        return -math.cos(self.alpha_ring) * self.r_c / self.r_bp


def planet_positions(gs: GearSetLike) -> tuple[float, ...]:
    """Angular positions ψ_n of the planets, radians (equally spaced unless given)."""
    if gs.planet_positions_deg is None:
        return tuple(2 * math.pi * n / gs.n_planets for n in range(gs.n_planets))
    return tuple(math.radians(p) for p in gs.planet_positions_deg)


def _standard(gs: GearSetLike) -> tuple[float, float, float, float, float]:
    a0 = math.radians(gs.pressure_angle_deg)
    m = gs.effective_module
    r_bs = m * gs.sun_teeth * math.cos(a0) / 2
    r_bp = m * gs.planet_teeth * math.cos(a0) / 2
    r_br = m * gs.ring_teeth * math.cos(a0) / 2
    a_w = gs.centre_distance if gs.centre_distance is not None else m * (gs.sun_teeth + gs.planet_teeth) / 2
    return a0, r_bs, r_bp, r_br, a_w


def derive_geometry(gs: GearSetLike, literal: bool = False) -> Geometry:
    """Radii and operating pressure angles used by the model.

    Parameters
    ----------
    gs : GearSetConfig
        The gear set.
    literal : bool
        Use the founding paper's equations as printed: the stated pitch radii in place of base radii
        and one pressure angle for both meshes. Not consistent with the tooth counts.

    Returns
    -------
    Geometry
    """
    psi = planet_positions(gs)
    if literal:
        assert gs.sun_pitch_radius and gs.planet_pitch_radius and gs.carrier_radius
        a = math.radians(gs.pressure_angle_deg)
        r_bs, r_bp = gs.sun_pitch_radius, gs.planet_pitch_radius
        return Geometry(r_bs, r_bp, r_bs + 2 * r_bp, gs.carrier_radius, a, a, psi, literal=True)
    _, r_bs, r_bp, r_br, a_w = _standard(gs)
    cs, cr = (r_bs + r_bp) / a_w, (r_br - r_bp) / a_w
    return Geometry(r_bs, r_bp, r_br, a_w, math.acos(cs), math.acos(cr), psi)


def geometry_violations(gs: GearSetLike) -> list[str]:
    """Every geometry rule the gear set breaks, one message each (empty when consistent).

    Rules: ring teeth more than planet teeth; planets do not overlap; the assembly condition
    ``(Z_s + Z_r)·ψ_n/2π ∈ ℤ``; concentricity ``Z_r = Z_s + 2·Z_p`` for an unshifted set; the radii
    identities ``r_c·cos α_sp = r_bs + r_bp`` and ``r_c·cos α_rp = r_br − r_bp`` (for stated
    operating angles and for stated radii); stated pitch radii ``r = m·z/2``.
    """
    out: list[str] = []
    zs, zp, zr, n = gs.sun_teeth, gs.planet_teeth, gs.ring_teeth, gs.n_planets
    if zr <= zp + 2:
        out.append(f"ring_teeth ({zr}) must exceed planet_teeth ({zp}) by more than 2")
        return out
    for i, psi in enumerate(planet_positions(gs)):
        k = (zs + zr) * psi / (2 * math.pi)
        if abs(k - round(k)) > 1e-6:
            out.append(
                f"assembly condition violated: (Z_s + Z_r)·ψ_n/360° = {k:.4g} is not an integer for "
                f"planet {i + 1} at {math.degrees(psi):.4g}°, so the planets cannot be assembled there"
            )
            break
    a0, r_bs, r_bp, r_br, a_w = _standard(gs)
    shifted = gs.profile_shifted
    if zr != zs + 2 * zp and not shifted:
        out.append(
            f"concentricity violated: Z_r = {zr} but Z_s + 2·Z_p = {zs + 2 * zp} for unshifted gears "
            "(set profile_shifted = true with the operating centre_distance for a shifted set)"
        )
    if shifted and gs.centre_distance is None:
        out.append("profile_shifted = true needs the operating centre_distance")
    cs, cr = (r_bs + r_bp) / a_w, (r_br - r_bp) / a_w
    for name, c in (("sun", cs), ("ring", cr)):
        if not 0.5 < c < 1.0:
            out.append(
                f"centre distance {a_w * 1e3:.6g} mm gives cos α_{name[0]}p = {c:.4f}: no feasible "
                f"operating pressure angle for the {name}-planet mesh"
            )
    if n > 1:
        tip_p = r_bp / math.cos(a0) + gs.effective_module  # standard addendum
        gap = 2 * a_w * math.sin(math.pi / n) - 2 * tip_p
        if gap <= 0:
            out.append(f"{n} planets of {zp} teeth overlap on a {a_w * 1e3:.6g} mm carrier radius")
    for name, stated, c in (
        ("sun", gs.sun_mesh_pressure_angle_deg, cs),
        ("ring", gs.ring_mesh_pressure_angle_deg, cr),
    ):
        if stated is not None and abs(math.cos(math.radians(stated)) - c) > _TOL * 10:
            rhs = "r_bs + r_bp" if name == "sun" else "r_br − r_bp"
            out.append(
                f"{name}-mesh radii identity violated: r_c·cos({stated}°) = "
                f"{a_w * math.cos(math.radians(stated)) * 1e3:.6g} mm but {rhs} = {c * a_w * 1e3:.6g} mm"
            )
    m = gs.effective_module
    for name, stated, z in (
        ("sun_pitch_radius", gs.sun_pitch_radius, zs),
        ("planet_pitch_radius", gs.planet_pitch_radius, zp),
    ):
        if stated is not None and abs(stated - m * z / 2) > _TOL * stated:
            out.append(
                f"{name} = {stated * 1e3:.6g} mm but m·z/2 = {m * z / 2 * 1e3:.6g} mm "
                f"(implied module {2 * stated / z * 1e3:.6g} mm, configured {m * 1e3:.6g} mm)"
            )
    if gs.carrier_radius is not None:
        if abs(gs.carrier_radius - a_w) > _TOL * a_w:
            out.append(
                f"carrier_radius = {gs.carrier_radius * 1e3:.6g} mm but the operating centre distance "
                f"is {a_w * 1e3:.6g} mm"
            )
        if gs.sun_pitch_radius is not None and gs.planet_pitch_radius is not None:
            c = math.cos(a0)
            lhs = gs.carrier_radius * c
            rhs = (gs.sun_pitch_radius + gs.planet_pitch_radius) * c
            if abs(lhs - rhs) > _TOL * lhs:
                out.append(
                    f"sun-mesh radii identity violated by the stated radii: r_c·cos α = "
                    f"{lhs * 1e3:.6g} mm but (r_s + r_p)·cos α = {rhs * 1e3:.6g} mm"
                )
    return out


def contact_ratios(gs: GearSetLike) -> tuple[float, float]:
    """Transverse contact ratios (ε_sp, ε_rp) for standard addenda (h_a = m) at the operating centre
    distance. Use the configured values when the real tip radii differ.

    ε = (length of the path of contact)/(base pitch), base pitch ``p_b = π·m·cos α₀``.
    """
    a0, r_bs, r_bp, r_br, a_w = _standard(gs)
    m = gs.effective_module
    ra_s = m * gs.sun_teeth / 2 + m
    ra_p = m * gs.planet_teeth / 2 + m
    ra_r = m * gs.ring_teeth / 2 - m  # internal gear: tip circle inside the pitch circle
    g = derive_geometry(gs)
    pb = math.pi * m * math.cos(a0)
    eps_s = (math.sqrt(ra_s**2 - r_bs**2) + math.sqrt(ra_p**2 - r_bp**2) - a_w * math.sin(g.alpha_sun)) / pb
    eps_r = (
        math.sqrt(ra_p**2 - r_bp**2) - math.sqrt(max(ra_r**2 - r_br**2, 0.0)) + a_w * math.sin(g.alpha_ring)
    ) / pb
    return float(np.clip(eps_s, 1.0001, 1.9999)), float(np.clip(eps_r, 1.0001, 1.9999))


def mesh_phases(gs: GearSetLike, in_phase: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """Mesh phases of each planet relative to planet 1, in mesh periods (Parker & Lin 2004).

    With the mesh cycle counted as ``Z_s·(θ_s − θ_c)/2π`` on the sun meshes and ``Z_r·(θ_c − θ_r)/2π``
    on the ring meshes, planet n at ψ_n lags by ``γ_sn = Z_s·ψ_n/2π`` on its sun mesh and leads by
    ``γ_rn = Z_r·ψ_n/2π`` on its ring mesh (both taken mod 1). For equally spaced planets satisfying
    the assembly condition the two agree mod 1.

    Returns
    -------
    gamma_sun, gamma_ring : ndarray
        Phase offsets, periods, in [0, 1). ``k_sn = k_s(p − γ_sn)``, ``k_rn = k_r(p + γ_rn)``.

    Examples
    --------
    >>> from epicycle.config import load_preset
    >>> gs, gr = mesh_phases(load_preset("nrel-5mw").gear_set)
    >>> [round(float(x), 4) for x in gs]
    [0.0, 0.3333, 0.6667]
    """
    psi = np.asarray(planet_positions(gs))
    if in_phase:
        z = np.zeros_like(psi)
        return z, z.copy()
    gamma_s = np.mod(gs.sun_teeth * psi / (2 * np.pi), 1.0)
    gamma_r = np.mod(gs.ring_teeth * psi / (2 * np.pi), 1.0)
    # an integer number of periods up to rounding is phase 0
    gamma_s[np.isclose(gamma_s, 1.0, atol=1e-9)] = 0.0
    gamma_r[np.isclose(gamma_r, 1.0, atol=1e-9)] = 0.0
    return gamma_s, gamma_r


def planet_tooth_offsets(gs: GearSetLike, in_phase: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """Orientation of each assembled planet's teeth at its sun and ring contacts, in teeth.

    A planet's teeth must mesh with the sun and the ring: a tooth of planet n meets each mesh at the
    same phase of that mesh's cycle as a tooth of planet 1 does. Against the geometric count
    ``Z_p·(θ_c + ψ_n − θ_n)/2π`` (planet angles zero at the start) this needs the offsets
    ``δ_rn ≡ γ_rn − Z_p·ψ_n/2π`` (ring contact) and ``δ_sn ≡ −γ_sn − Z_p·ψ_n/2π`` (sun contact), mod 1,
    with :func:`mesh_phases` γ. δ_rn is taken in [−½, ½) and δ_sn nearest to it: for a set that
    can be assembled (``(Z_s + Z_r)·ψ_n/2π`` whole) the two are one orientation of the planet; for
    one that cannot, each contact keeps its own mesh's phase.

    Returns
    -------
    delta_sun, delta_ring : ndarray
        Offsets per planet, teeth (planet 1: 0).

    Examples
    --------
    >>> from epicycle.config import load_preset
    >>> ds, dr = planet_tooth_offsets(load_preset("paper").gear_set)   # 18/34/87
    >>> [round(float(x), 4) for x in dr], bool(np.allclose(ds, dr))
    ([0.0, -0.3333, 0.3333], True)
    """
    gamma_s, gamma_r = mesh_phases(gs, in_phase)
    turn = gs.planet_teeth * np.asarray(planet_positions(gs)) / (2 * np.pi)
    d_r = gamma_r - turn
    d_r = d_r - np.floor(d_r + 0.5)
    d_s = -gamma_s - turn - d_r
    return d_r + d_s - np.floor(d_s + 0.5), d_r


def planet_tooth_count(
    gs: GearSetLike, carrier_angle, planet: int, flank: str, in_phase: bool = False
) -> np.ndarray:
    """Which tooth of a planet faces its sun or ring contact at a carrier angle (rigid motion).

    Tooth k (from 1) of planet n meets the mesh of ``flank`` ("sun" or "ring") when the count is
    ``k − 1`` (mod Z_p): ``Z_r·θ_c/2π + Z_p·ψ_n/2π + δ_n`` at the ring contact and ``Z_p/2`` more
    at the sun contact (half a planet turn away, the opposite flank), δ from
    :func:`planet_tooth_offsets`; θ_c is the carrier angle against the fixed ring, zero when planet 1
    stands at ψ = 0. Against the mesh clock ``Z_r·θ_c/2π`` planet n's teeth thus engage at the
    mesh phase ``−γ_rn`` on the ring flank and ``γ_sn − Z_p/2`` on the sun flank (mod 1): the
    planets differ in their impacts' mesh phase only where their meshes differ in phase.

    Parameters
    ----------
    gs : GearSetLike
    carrier_angle : array_like
        Carrier angle, rad.
    planet : int
        Planet number, from 1.
    flank : {"sun", "ring"}
    in_phase : bool
        Meshes taken in phase (``mesh.phasing = "in_phase"``).

    Returns
    -------
    ndarray
        The count, teeth (not reduced mod Z_p).

    Examples
    --------
    >>> from epicycle.config import load_preset
    >>> gs = load_preset("nrel-5mw").gear_set                      # 19/17/56
    >>> [round(float(planet_tooth_count(gs, 0.0, n, "ring")) % 1, 4) for n in (1, 2, 3)]
    [0.0, 0.6667, 0.3333]
    """
    if flank not in ("sun", "ring"):
        raise ValueError(f"flank must be 'sun' or 'ring', not {flank!r}")
    d_s, d_r = planet_tooth_offsets(gs, in_phase)
    psi = planet_positions(gs)[planet - 1]
    count = gs.ring_teeth * np.asarray(carrier_angle, dtype=float) / (2 * np.pi)
    count = count + gs.planet_teeth * psi / (2 * np.pi)
    if flank == "sun":
        return count + 0.5 * gs.planet_teeth + d_s[planet - 1]
    return count + d_r[planet - 1]
