"""The planet's family and statistic on a PMSG's stator currents: its whole impact comb, each line
weighted by the signal-to-noise ratio an impact train through an inertial drivetrain gives it.

A stator record's monitored channel (:data:`epicycle.diagnosis.stator.STATOR_SIGNAL`, the
instantaneous frequency of the currents' space vector) follows the generator's speed. On a turbine
in turbulent wind its spectrum has two parts the DC records do not have: below the drivetrain's
first mode (2.2 Hz on the NREL 5 MW: carrier orders 11–15) the wind's own speed fluctuations, and
above it the white noise of the phase currents *differentiated*, a floor rising as ``f²``. A planet
spall's impacts (one per planet-tooth cycle, ``f_p = f_m/Z_p``) put power on every multiple of
``f_p``; above the drivetrain mode the generator side responds to them as a free inertia, its speed
``∝ 1/f`` (measured on ``nrel-5mw-turbine``: a 20 µm planet spall's excess line power × order²
falls by a factor 3–6 from order 23 to order 79; docs/generator.md). So the signal-to-noise ratio
of line ``k·f_p`` is about ``c/(f_k²·D(f_k))``, ``D`` the record's noise density there: it peaks between the
turbulence and the rising floor (harmonics 8–13 of ``f_p``, carrier orders 26–43) — lines that the
default family (harmonics 1–4 and the mesh sidebands ``l·f_m ± k·f_p``, |k| ≤ 3) leaves out. With
the default family and equal weights the 20 µm spall read 0.46–0.90 of its threshold at 20 dB
(below the currents' ripple); most of the family's lines carry only noise and raise the threshold.

Here, for a stator record only (:func:`is_stator_analysis`), the planet's family is its whole comb
in the analysis band (:func:`planet_comb`; the mesh harmonics and lines within 2.5 bins of another
location's line or of a mesh harmonic left out, as for every family), and its statistic is the
locally optimal one for weak lines of known relative strength: ``Σ w_k·T_k`` with ``T_k`` each
line's noise-normalised lobe power (:func:`epicycle.diagnosis.lines.line_statistics`) and
``w_k ∝`` its expected SNR (:func:`comb_weights`), normalised to a mean of 1 so that under "no
defect" the statistic still averages the number of lines. The Monte Carlo null applies the *same*
weights to the noise records' line statistics (:func:`epicycle.diagnosis.thresholds.null_thresholds`,
``weights``): the weights are fixed numbers of the record, so the threshold is that of the
weighted sum. The sun and the ring keep the equal-weight statistic, and a DC record's families and
statistics do not change.

Why not the model's own line pattern (the healthy model plus an equivalent spall, run through the
same pipeline): the diagnosis model of a turbine record (``nrel-5mw-pmsg``) carries the rotor rigid
on the carrier, and its 12.41 Hz torsional mode puts the spall's power at carrier orders 59–63
(16 m/s; 2e5–6e5 × the turbine's line SNR there), where the turbine record's lines stand at
0.12–0.14 of their noise (measured). Weights from that pattern watch those two lines: on the
turbine's planet record at 16 m/s their deflection is 0.32 standard deviations of the null,
against 4.6 for :func:`comb_weights`.
"""

from __future__ import annotations

import numpy as np

from epicycle.diagnosis.lines import line_bins
from epicycle.diagnosis.stator import STATOR_SIGNAL
from epicycle.diagnosis.thresholds import residual_density

WEIGHTED = ("planet",)  # the locations whose stator statistic is weighted
GUARD_BINS = 2.5  # comb lines this close (bins) to another location's line or a mesh harmonic: left out


def is_stator_analysis(channels) -> bool:
    """Whether the channels analysed are a stator record's (they hold :data:`STATOR_SIGNAL`)."""
    return STATOR_SIGNAL in channels


def planet_comb(
    families: dict[str, np.ndarray], ff: dict[str, float], band: float, resolution: float
) -> np.ndarray:
    """The planet's lines for a stator record: every multiple of the planet's defect frequency
    ``ff["planet_local"]`` between 2 bins and ``band`` (Hz or orders), without those within 2.5
    bins (``resolution`` is a bin) of a mesh harmonic or of another location's line in
    ``families``, together with the planet's own lines of ``families`` (those that survive).

    Examples
    --------
    >>> fam = {"sun": np.array([8.84]), "planet": np.array([3.29]), "ring": np.array([3.0])}
    >>> planet_comb(fam, {"planet_local": 56 / 17, "mesh": 56.0}, 14.0, 0.1).round(2).tolist()
    [3.29, 6.59, 9.88, 13.18]
    >>> planet_comb(fam, {"planet_local": 3.0, "mesh": 56.0}, 14.0, 0.1).round(2).tolist()
    [3.29, 6.0, 12.0]

    (3 is the ring's line, 9 lies within 2.5 bins of the sun's 8.84.)
    """
    f_p, f_m = ff["planet_local"], ff["mesh"]
    comb = f_p * np.arange(1, int(band / f_p) + 1)
    comb = comb[comb > 2 * resolution]
    others = [v for k, v in families.items() if k != "planet"]
    mesh = f_m * np.arange(1, int(band / f_m) + 2)
    near = np.concatenate([*others, mesh])
    tol = GUARD_BINS * resolution
    keep = np.array([np.min(np.abs(near - x)) > tol for x in comb], dtype=bool)
    own = np.asarray(families.get("planet", np.array([])), dtype=float)
    merged = np.concatenate([own, comb[keep]])
    if merged.size == 0:
        return merged
    merged = np.sort(merged)
    return merged[np.r_[True, np.diff(merged) > 0.5 * resolution]]


def comb_weights(f: np.ndarray, p: np.ndarray, lines: np.ndarray, guard: np.ndarray) -> np.ndarray:
    """Each line's weight ``∝ 1/(f_k²·D(f_k))``, its expected SNR (module text), normalised to a
    mean of 1: ``D`` the spectrum ``p``'s noise density at the line, the guarded bins left out
    (:func:`epicycle.diagnosis.thresholds.residual_density`: a smooth estimate over ±80 bins, so
    that a weight scatters little with the record's noise).

    Examples
    --------
    >>> f = np.arange(4001) * 0.05
    >>> p = 1e-3 * (1 + f**2)                            # a floor rising as f², as a stator record's
    >>> w = comb_weights(f, p, np.array([10.0, 20.0, 40.0]), np.zeros(f.size, bool))
    >>> (w / w[-1]).round(1).tolist()     # 1/(f²·(1 + f²)): 254, 16.0 (D smoothed over ±80 bins)
    [267.0, 16.1, 1.0]
    """
    if lines.size == 0:
        return np.ones(0)
    density = residual_density(f, p, guard)[line_bins(f, lines)]
    w = 1.0 / (np.square(lines) * np.maximum(density, 1e-300))
    return w / w.mean()


def stator_weights(
    spectra: dict[str, tuple[np.ndarray, np.ndarray]], families: dict[str, np.ndarray], guard: np.ndarray
) -> dict[str, np.ndarray]:
    """The weights of the :data:`WEIGHTED` locations' lines, shape (channels, lines) in the order of
    ``spectra``, normalised to a mean of 1 over all of them (:func:`comb_weights` per channel)."""
    out = {}
    for loc in WEIGHTED:
        lines = families[loc]
        if lines.size:
            w = np.stack([comb_weights(f, p, lines, guard) for f, p in spectra.values()])
            out[loc] = w / w.mean()
    return out
