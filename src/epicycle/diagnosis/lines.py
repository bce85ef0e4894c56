"""Spectral lines of the diagnosis: spectra, the locations' line families, and each line's
noise-normalised power.

Conventions (see :mod:`epicycle.diagnosis`): the power spectral density is a Hann periodogram; a
line's power is the sum over its ±2-bin Hann lobe (leakage-corrected, the
:func:`epicycle.signal.amplitude_at` convention); its local noise floor is the *mean* PSD over
±40 bins around it, the guarded bins (every family line and mesh harmonic ±3 bins) left out.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from epicycle.diagnosis.settings import DiagnosisSettings

LOCATIONS = ("sun", "planet", "ring")
# the key of each location's defect frequency in :func:`epicycle.gears.kinematics.fault_frequencies`
DEFECT_FREQUENCY = {"sun": "sun_local", "planet": "planet_local", "ring": "ring_local"}
FLOOR_BINS = 40  # half-width of the noise-floor window, bins
LOBE_BINS = 5  # bins of a line's Hann lobe (±2)


def decimate(x: np.ndarray, fs: float, f_max: float) -> tuple[np.ndarray, float]:
    """Low-pass and down-sample to about 4·f_max (scipy FIR decimation, zero phase).

    The mean is taken out before filtering and put back after: scipy's polyphase filter sees zeros
    beyond the record's ends, so a current's mean would otherwise droop over the first and last
    filter lengths (to two thirds of it on ``nrel-5mw``'s generator current, 45 times its ripple).

    Examples
    --------
    >>> y, rate = decimate(np.zeros(4000), 1000.0, 10.0)
    >>> rate, y.size
    (50.0, 200)
    >>> y, _ = decimate(np.full(4000, 500.0), 1000.0, 10.0)  # a constant stays constant at the ends
    >>> float(np.ptp(y)) < 1e-9
    True
    """
    from scipy.signal import decimate as fir_decimate

    q = int(fs // (4 * f_max))
    y, rate = np.asarray(x, dtype=float), fs
    mean = float(np.mean(y)) if q > 1 else 0.0
    y = y - mean
    while q > 1:
        step = min(q, 10)
        y = fir_decimate(y, step, ftype="fir", zero_phase=True)
        rate /= step
        q = int(rate // (4 * f_max))
    return y + mean, rate


def line_bins(f: np.ndarray, lines: np.ndarray) -> np.ndarray:
    """The bin nearest each line, kept 2 bins inside the spectrum (so its lobe fits)."""
    return np.clip(np.rint(lines / (f[1] - f[0])).astype(int), 2, f.size - 3)


def noise_floors(
    f: np.ndarray, p: np.ndarray, lines: np.ndarray, guard: np.ndarray, fallback: np.ndarray | None = None
) -> np.ndarray:
    """Local noise floor (PSD, units²/Hz) at each line: the *mean* PSD over ±40 bins, the bins in
    ``guard`` left out; with 8 or fewer bins left, ``fallback`` (floors of the same shape, e.g. with
    a smaller guard) or else the mean of the whole spectrum (DC excluded).
    ``p`` may hold several spectra along its leading axes (one floor per spectrum and line).

    Examples
    --------
    >>> f = np.arange(200.0)
    >>> noise_floors(f, np.full(200, 3.0), np.array([100.0]), np.zeros(200, dtype=bool)).tolist()
    [3.0]
    """
    p = np.asarray(p)
    w = np.where(guard, 0.0, p)  # ``p`` may hold several spectra along its leading axes
    c = np.where(guard, 0.0, 1.0)
    cs_w = np.concatenate([np.zeros((*p.shape[:-1], 1)), np.cumsum(w, axis=-1)], axis=-1)
    cs_c = np.r_[0.0, np.cumsum(c)]
    idx = line_bins(f, lines)
    lo, hi = np.maximum(idx - FLOOR_BINS, 1), np.minimum(idx + FLOOR_BINS + 1, f.size)
    count = cs_c[hi] - cs_c[lo]
    whole = np.mean(p[..., 1:], axis=-1, keepdims=True) if fallback is None else fallback
    return np.where(count > 8, (cs_w[..., hi] - cs_w[..., lo]) / np.maximum(count, 1), whole)


def lobe_powers(f: np.ndarray, p: np.ndarray, lines: np.ndarray) -> np.ndarray:
    """Power in the ±2-bin Hann lobe of each line, units² (leakage-corrected line power); ``p`` may
    hold several spectra along its leading axes."""
    df = f[1] - f[0]
    idx = line_bins(f, lines)
    return (p[..., idx - 2] + p[..., idx - 1] + p[..., idx] + p[..., idx + 1] + p[..., idx + 2]) * df


def lobe_noise(
    f: np.ndarray, p: np.ndarray, lines: np.ndarray, guard: np.ndarray, fallback: np.ndarray | None = None
) -> np.ndarray:
    """The noise power expected in each line's lobe, units²: floor × 5 bins (:func:`noise_floors`,
    its ``fallback`` floors where ``guard`` leaves too few bins)."""
    return LOBE_BINS * noise_floors(f, p, lines, guard, fallback) * (f[1] - f[0])


def line_statistics(f: np.ndarray, p: np.ndarray, lines: np.ndarray, guard: np.ndarray) -> np.ndarray:
    """Noise-normalised power at each line: lobe power over the noise expected in the lobe (about
    1 per line on pure noise)."""
    return lobe_powers(f, p, lines) / np.maximum(lobe_noise(f, p, lines, guard), 1e-300)


def excess_power(f: np.ndarray, p: np.ndarray, lines: np.ndarray, guard: np.ndarray) -> float:
    """Σ over the lines of (lobe power − the noise expected in the lobe), units², each floored at 0."""
    noise = lobe_noise(f, p, lines, guard)
    return float(np.sum(np.clip(lobe_powers(f, p, lines) - noise, 0, None)))


def phased_orders(
    teeth: int, psi: np.ndarray, gamma: np.ndarray, settings: DiagnosisSettings
) -> list[tuple[int, int]]:
    """The lines a one-tooth defect on the sun or the ring puts on the shafts, as ``(l, q)``: mesh
    harmonic ``l`` (0 for the defect's own harmonics) and defect order ``q``, the line lying at
    ``(q + l·Z)`` orders of the gear's rotation against the carrier (Z its teeth).

    Planet n's mesh with the defective gear is ``k(p ± γ_n)·(1 − D(c − Z·ψ_n/2π))`` (mesh cycle p,
    tooth count c, :func:`epicycle.gears.geometry.mesh_phases` γ, here with the defective gear's sign
    taken into ``gamma``): its ``(l, q)`` term carries the factor ``exp(i·(q·ψ_n + 2π·l·γ_n))``, and
    the shafts see the *sum* over the N planets, ``|Σ_n exp(i·(q·ψ_n + 2π·l·γ_n))|``. A term is kept
    when that sum reaches N/2. Equally spaced planets in phase (γ = 0): ``q ≡ 0 (mod N)``, the
    classical ``l·f_m + k·f_d``; sequentially phased (γ_n = Z·ψ_n/2π): ``q + l·Z ≡ 0 (mod N)``, every
    line a multiple of ``f_d`` (for l·Z ≢ 0 the sidebands are not ``l·f_m ± k·f_d``).
    Per l ≥ 1 the ``sidebands`` kept terms nearest to ``q = 0`` on each side; for l = 0 the first
    ``harmonics`` kept q > 0.

    Examples
    --------
    >>> psi = 2 * np.pi * np.arange(3) / 3
    >>> s = DiagnosisSettings(harmonics=2, mesh_harmonics=1, sidebands=2)
    >>> [q + 56 * l for l, q in phased_orders(56, psi, 56 * psi / (2 * np.pi), s)]  # sequential
    [3, 6, 51, 54, 57, 60]
    >>> [q + 56 * l for l, q in phased_orders(56, psi, 0 * psi, s)]                 # in phase
    [3, 6, 50, 53, 59, 62]
    """
    n = psi.size

    def kept(lm: int, q: int) -> bool:
        return abs(np.sum(np.exp(1j * (q * psi + 2 * np.pi * lm * gamma)))) >= 0.5 * n

    span = (settings.sidebands + 1) * n + settings.harmonics * n + 1
    out = [(0, q) for q in range(1, span) if kept(0, q)][: settings.harmonics]
    for lm in range(1, settings.mesh_harmonics + 1):
        below = [(lm, q) for q in range(-1, -span, -1) if kept(lm, q)][: settings.sidebands]
        above = [(lm, q) for q in range(1, span) if kept(lm, q)][: settings.sidebands]
        out += sorted(below) + above
    return out


def shared_defects(config) -> dict[str, tuple[int, np.ndarray, np.ndarray]]:
    """The gears whose tooth defect every planet meets (sun, ring): teeth Z, and the planet
    positions ψ_n and mesh phases γ_n (:func:`epicycle.gears.geometry.mesh_phases`) with the signs
    they take in the planet-n mesh: the sun's tooth count ``Z_s·(θ_s − θ_c − ψ_n)/2π`` and cycle
    ``p − γ_sn``, the ring's ``Z_r·(θ_c + ψ_n − θ_r)/2π`` and ``p + γ_rn``."""
    from epicycle.gears.geometry import mesh_phases, planet_positions

    gs = config.gear_set
    gamma_s, gamma_r = mesh_phases(gs, in_phase=config.mesh.phasing == "in_phase")
    psi = np.asarray(planet_positions(gs))
    return {"sun": (gs.sun_teeth, -psi, -gamma_s), "ring": (gs.ring_teeth, psi, gamma_r)}


def line_families(
    config, f_c: float, fs: float, resolution: float, settings: DiagnosisSettings
) -> tuple[dict[str, np.ndarray], dict[str, float]]:
    """Each location's lines, Hz, and the fault frequencies at carrier frequency ``f_c``.

    A planet's family is ``k·f_d`` (k = 1…harmonics) and ``l·f_m + k·f_d`` (l = 1…mesh_harmonics,
    k = ±1…±sidebands); the sun's and the ring's are the lines their defect's comb keeps once
    summed over the N planets (:func:`phased_orders`: the same counts, the sidebands shifted to
    the multiples of ``f_d`` for sequentially phased sets). Lines between 2 bins and 0.45·fs,
    without those within 2.5 bins (``resolution`` is a bin, Hz) of another location's line or of a
    mesh harmonic.
    """
    from epicycle.gears.kinematics import fault_frequencies

    gs = config.gear_set
    ff = fault_frequencies(gs.sun_teeth, gs.planet_teeth, gs.ring_teeth, gs.n_planets, f_c)
    f_m = ff["mesh"]
    shared = shared_defects(config)
    raw = {}
    for loc in LOCATIONS:
        if loc in shared:
            z, p_, g_ = shared[loc]
            lines = [(q + lm * z) * f_m / z for lm, q in phased_orders(z, p_, g_, settings)]
        else:
            f_d = ff[DEFECT_FREQUENCY[loc]]
            lines = [k * f_d for k in range(1, settings.harmonics + 1)]
            lines += [
                lm * f_m + k * f_d
                for lm in range(1, settings.mesh_harmonics + 1)
                for k in range(-settings.sidebands, settings.sidebands + 1)
                if k
            ]
        raw[loc] = np.array([x for x in lines if 2 * resolution < x < 0.45 * fs])
    mesh = np.array([lm * f_m for lm in range(1, settings.mesh_harmonics + 4)])
    tol = 2.5 * resolution
    out = {}
    for loc, lines in raw.items():
        others = np.concatenate([v for k, v in raw.items() if k != loc] + [mesh])
        keep = [x for x in lines if np.min(np.abs(others - x)) > tol]
        out[loc] = np.array(keep)
    return out, ff


def exclusive_lines(
    config, families: dict[str, np.ndarray], f_m: float, resolution: float
) -> dict[str, np.ndarray]:
    """Per location, which of its lines no other location's impact comb can reach (used to locate).

    An impact train puts power on the lines :func:`phased_orders` keeps: on a lattice of spacing
    ``g·f_m/Z`` (sun Z_s, ring Z_r; g the gcd of the kept orders ``q + l·Z``: ``gcd(Z, N)`` in
    phase, N sequentially phased); a planet's, ``f_m/Z_p``. A line within 2.5 bins of such a
    multiple for another location is shared: with Z_p = 33 and N = 3 a planet spall's 11th
    harmonic is the sun's ``f_m/3``. Shared lines count for detection, not for deciding where the
    defect is.
    """
    wide = DiagnosisSettings(harmonics=4, mesh_harmonics=3, sidebands=3)
    spacing = {"planet": f_m / config.gear_set.planet_teeth}
    for loc, (z, p_, g_) in shared_defects(config).items():
        g = math.gcd(*[abs(q + lm * z) for lm, q in phased_orders(z, p_, g_, wide)])
        spacing[loc] = g / z * f_m
    tol = 2.5 * resolution
    out = {}
    for loc, lines in families.items():
        shared = np.zeros(lines.size, dtype=bool)
        for other, d in spacing.items():
            if other != loc:
                shared |= np.abs(lines - np.round(lines / d) * d) <= tol
        out[loc] = ~shared
    return out


def guard_mask(
    f: np.ndarray, families: dict[str, np.ndarray], ff: dict[str, Any], resolution: float
) -> np.ndarray:
    """The bins within 3 bins (``resolution``, Hz) of a family line or of mesh harmonics 1–7:
    left out of the noise floors."""
    marks = np.concatenate([*families.values(), [h * ff["mesh"] for h in range(1, 8)]])
    g = np.zeros(f.size, dtype=bool)
    for x in marks:
        g |= np.abs(f - x) <= 3 * resolution
    return g
