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
locally optimal one for weak lines of known relative strength, across the lines and within each
line's lobe: ``Σ w_k·T_k`` with ``T_k`` each line's bins weighted by the window's response to a
line at its exact order, over the local floor (:func:`matched_statistics`; 1 on average on noise,
as the equal-weight lobe's :func:`epicycle.diagnosis.lines.line_statistics`), and ``w_k ∝`` its
expected SNR (:func:`comb_weights`), normalised to a mean of 1 so that under "no defect" the
statistic still averages the number of lines. The Monte Carlo null builds the *same* terms
(:func:`weighted_statistics`) with the record's weights on noise records drawn as
:func:`epicycle.diagnosis.thresholds.null_thresholds` draws them (white, or the record's own, with
the carried lines; :func:`weighted_null_thresholds`): the weights are fixed numbers of the
record, so the threshold is that of the weighted sum; its quantile is the Pearson type III law's
(:func:`skewed_quantile`: a sum with a few large weights is more skewed than a gamma law). The
sun and the ring keep the equal-weight statistic and :func:`~epicycle.diagnosis.thresholds.null_thresholds`'
thresholds, and a DC record's families, statistics and thresholds do not change (this module's
statistic, null and thresholds are taken only for the stator signal).

Why not the model's own line pattern (the healthy model plus an equivalent spall, run through the
same pipeline): the diagnosis model of a turbine record (``nrel-5mw-pmsg``) carries the rotor rigid
on the carrier, and its 12.41 Hz torsional mode puts the spall's power at carrier orders 59–63
(16 m/s; 2e5–6e5 × the turbine's line SNR there), where the turbine record's lines stand at
0.12–0.14 of their noise (measured). Weights from that pattern watch those two lines: on the
turbine's planet record at 16 m/s their deflection is 0.32 standard deviations of the null,
against 4.6 for :func:`comb_weights`.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from epicycle.diagnosis.lines import LOCATIONS, guard_mask, line_bins, noise_floors
from epicycle.diagnosis.settings import DiagnosisSettings
from epicycle.diagnosis.stator import STATOR_SIGNAL
from epicycle.diagnosis.thresholds import null_noise, residual_density
from epicycle.signal import psd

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


def lobe_kernel(f: np.ndarray, lines: np.ndarray) -> np.ndarray:
    """The periodic Hann window's power response to a line at each of ``lines`` (exact
    frequencies) on the ±2 bins about its nearest bin, shape (lines, 5): ``(sinc(u)/(1 − u²))²``
    at ``u`` bins from the line (1 at the line, 1/4 one bin away).

    Examples
    --------
    >>> lobe_kernel(np.arange(100.0), np.array([40.0, 40.5])).round(3).tolist()
    [[0.0, 0.25, 1.0, 0.25, 0.0], [0.001, 0.029, 0.721, 0.721, 0.029]]
    """
    idx = line_bins(f, lines)
    u = np.arange(-2, 3)[None, :] - (np.asarray(lines, dtype=float) / (f[1] - f[0]) - idx)[:, None]
    at_one = np.abs(np.abs(u) - 1) < 1e-9
    amp = np.where(at_one, 0.5, np.sinc(u) / np.where(at_one, 1.0, 1 - u**2))
    return amp**2


def matched_statistics(f: np.ndarray, p: np.ndarray, lines: np.ndarray, guard: np.ndarray) -> np.ndarray:
    """Each line's statistic with its ±2 bins weighted by the window's response to it
    (:func:`lobe_kernel`): ``Σ_b h_b·p_b / (floor·Σ_b h_b)``, 1 on average on noise as
    :func:`epicycle.diagnosis.lines.line_statistics`' lobe power over its noise is, the floor the
    same local mean PSD (:func:`~epicycle.diagnosis.lines.noise_floors`). The equal-weight lobe
    counts the noise of 5 bins for the power of about 2 (a line between two bins) or 1.5 (on a
    bin); weighted by the response, a weak line stands 1.7–1.9 times as many standard deviations
    above the noise (measured on white noise). ``p`` may hold several spectra along its leading
    axes.

    Examples
    --------
    >>> f = np.arange(2001) * 0.5
    >>> p = np.random.default_rng(0).exponential(size=(2000, f.size))       # periodograms of noise
    >>> t = matched_statistics(f, p, np.array([200.0, 300.25]), np.zeros(f.size, bool))
    >>> t.mean(axis=0).round(1).tolist()
    [1.0, 1.0]
    """
    h = lobe_kernel(f, lines)
    bins = line_bins(f, lines)[:, None] + np.arange(-2, 3)[None, :]
    num = np.sum(np.asarray(p)[..., bins] * h, axis=-1)
    floor = noise_floors(f, p, lines, guard)
    return num / (np.maximum(floor, 1e-300) * h.sum(axis=1))


def weighted_statistics(
    f: np.ndarray, p: np.ndarray, lines: np.ndarray, guard: np.ndarray, weights: np.ndarray
) -> np.ndarray:
    """The weighted location's line terms ``w_k·T_k`` (:func:`matched_statistics`; ``weights``
    broadcast against its trailing axes): what the record's statistic and its Monte Carlo null
    sum (:func:`epicycle.diagnosis.thresholds.null_statistics`)."""
    return matched_statistics(f, p, lines, guard) * weights


def skewed_quantile(values: np.ndarray, q: float) -> float:
    """The ``q`` quantile of the Pearson type III (shifted gamma) distribution with the mean,
    variance and skewness of ``values``, the skewness at least a gamma's of that mean and variance
    (``2/√shape``); infinite when the values do not vary.

    A weighted sum of line statistics, few of its weights large, is more skewed than the gamma
    law of its mean and variance (measured on a stator record's planet comb, 41 lines: skewness
    0.75 against the gamma's 0.50), and the gamma's quantiles from 100 null records were exceeded
    by 0.65 % of fresh ones at a designed 0.33 % (this quantile: 0.48 %; from 200 records 0.58 and
    0.42 %).

    Examples
    --------
    >>> from epicycle.diagnosis.thresholds import gamma_quantile
    >>> x = np.random.default_rng(0).exponential(size=20000)        # a gamma law: the same quantile
    >>> round(skewed_quantile(x, 0.5), 2), round(gamma_quantile(x, 0.5), 2)
    (0.69, 0.69)
    >>> y = x[:10000] + 3.0 * x[10000:] ** 2                        # more skewed than its gamma
    >>> skewed_quantile(y, 0.997) > gamma_quantile(y, 0.997)
    True
    """
    from scipy.stats import pearson3, skew

    if values.var() <= 0:
        return math.inf
    floor = 2.0 / math.sqrt(values.mean() ** 2 / values.var()) if values.mean() > 0 else 0.0
    shape = max(float(skew(values)), floor)
    return float(pearson3.ppf(q, shape, loc=values.mean(), scale=values.std(ddof=1)))


def weighted_null_thresholds(
    n_samples: int,
    fs: float,
    families: dict[str, np.ndarray],
    ff: dict[str, Any],
    resolution: float,
    settings: DiagnosisSettings,
    masks: dict[str, np.ndarray],
    weights: dict[str, np.ndarray],
    densities=None,
    tones: tuple[np.ndarray, np.ndarray] | None = None,
) -> tuple[dict[str, float], dict[str, float]]:
    """The thresholds of the locations in ``weights`` (whole family, and its lines in ``masks``):
    the (1 − α/3) quantile (:func:`skewed_quantile`) of their weighted statistics
    (:func:`weighted_statistics`, the record's ``weights`` of shape (channels, lines)) on
    ``settings.realizations`` noise records of ``n_samples`` at ``fs``, drawn as
    :func:`epicycle.diagnosis.thresholds.null_noise` draws them for the other locations: white,
    or of the channels' ``densities``, with the carried lines ``tones`` added.
    """
    n_channels = next(iter(weights.values())).shape[0]
    guard = guard_mask(np.fft.rfftfreq(n_samples, 1 / fs), families, ff, resolution)
    whole: dict[str, list[np.ndarray]] = {loc: [] for loc in weights}
    own: dict[str, list[np.ndarray]] = {loc: [] for loc in weights}
    for noise in null_noise(n_samples, fs, n_channels, settings, densities, tones):
        f, p = psd(noise, fs)
        for loc, w in weights.items():
            line = weighted_statistics(f, p, families[loc], guard, w)  # (records, channels, lines)
            whole[loc].append(line.sum(axis=(1, 2)))
            own[loc].append(line[..., masks[loc]].sum(axis=(1, 2)))
    q = 1 - settings.false_alarm_rate / len(LOCATIONS)
    return (
        {loc: skewed_quantile(np.concatenate(v), q) for loc, v in whole.items()},
        {loc: skewed_quantile(np.concatenate(v), q) for loc, v in own.items()},
    )
