"""Detection thresholds under "no defect": Monte Carlo on Gaussian noise (white, or shaped like the
record's own residual spectrum), optionally with the lines a healthy machine carries.

On white noise without carried lines (the default null) the threshold is the quantile of the
statistic's exact sum structure over the Monte Carlo's pooled line values
(:func:`pooled_sum_quantile`); otherwise a gamma law fitted to the Monte Carlo's sums."""

from __future__ import annotations

import math
from collections.abc import Iterator, Sequence
from typing import Any

import numpy as np

from epicycle.diagnosis.lines import (
    FLOOR_BINS,
    LOBE_BINS,
    LOCATIONS,
    guard_mask,
    line_bins,
    line_statistics,
    lobe_noise,
    lobe_powers,
)
from epicycle.diagnosis.settings import DiagnosisSettings
from epicycle.signal import psd

BATCH = 25  # noise records per batch (memory: BATCH × channels × samples floats)
CLUSTER_BINS = LOBE_BINS + 1  # lines this close (bins) share raw DFT bins through the Hann lobe
GRID_STEP = 0.01  # grid of :func:`pooled_sum_quantile`, in units of a line's lobe noise
SHAPE_BINS = 2 * FLOOR_BINS  # half-width of the running mean of the log PSD in
# :func:`residual_density`, bins: twice the noise floor's (a line's statistic only sees the
# spectrum's shape within its floor window; a shape smoothed over less scatters *within* that
# window, ±26 % per line at 15 bins, and the threshold followed that scatter)


def gamma_quantile(values: np.ndarray, q: float) -> float:
    """The ``q`` quantile of the gamma distribution with the mean and variance of ``values``
    (method of moments); infinite when the values do not vary.

    Examples
    --------
    >>> round(gamma_quantile(np.random.default_rng(0).exponential(size=20000), 0.5), 2)
    0.69
    >>> gamma_quantile(np.zeros(5), 0.99)
    inf
    """
    from scipy.stats import gamma

    if values.var() <= 0:
        return math.inf
    return float(gamma.ppf(q, values.mean() ** 2 / values.var(), scale=values.var() / values.mean()))


def null_statistics(
    noise: np.ndarray,
    fs: float,
    families: dict[str, np.ndarray],
    guard: np.ndarray,
    masks: dict[str, np.ndarray],
) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
    """Each location's statistic (whole family, and its lines in ``masks``) on noise records
    ``noise`` of shape (records, channels, samples), summed over the channels as the record's are.

    Examples
    --------
    >>> fam = {"sun": np.array([50.0]), "planet": np.array([]), "ring": np.array([])}
    >>> x = np.random.default_rng(1).normal(size=(400, 1, 2000))
    >>> g = np.zeros(1001, dtype=bool)
    >>> whole, own = null_statistics(x, 1000.0, fam, g, {k: np.ones(v.size, bool) for k, v in fam.items()})
    >>> round(float(whole["sun"].mean()), 1)     # a line's lobe over the expected noise: about 1
    1.0
    """
    f, p = psd(noise, fs)
    whole = {loc: np.zeros(noise.shape[0]) for loc in LOCATIONS}
    own = {loc: np.zeros(noise.shape[0]) for loc in LOCATIONS}
    for loc in LOCATIONS:
        if families[loc].size:
            line = line_statistics(f, p, families[loc], guard)  # (records, channels, lines)
            whole[loc] = line.sum(axis=(1, 2))
            own[loc] = line[..., masks[loc]].sum(axis=(1, 2))
    return whole, own


def null_thresholds(
    n_samples: int,
    fs: float,
    families: dict[str, np.ndarray],
    ff: dict[str, Any],
    resolution: float,
    n_channels: int,
    settings: DiagnosisSettings,
    masks: dict[str, np.ndarray],
    densities: Sequence[np.ndarray] | None = None,
    tones: tuple[np.ndarray, np.ndarray] | None = None,
) -> tuple[dict[str, float], dict[str, float]]:
    """Each location's threshold: the (1 − α/3) quantile of its statistic under "no defect".

    ``settings.realizations`` noise records of ``n_samples`` at ``fs`` (``n_channels`` channels
    each, summed as the record's channels are) give the statistic's null (Bonferroni over the three
    locations). Returned for the whole family (detection) and for its lines in ``masks``
    (location), from the same noise; the guard is that of ``families`` (see
    :func:`epicycle.diagnosis.lines.guard_mask`).

    On white noise without ``tones`` (the default) the quantile is that of the statistic's sum
    over its lines (:func:`pooled_null_thresholds`): each line's value drawn from the values of
    every line of every record, the lines independent but for those sharing DFT bins. The
    records' 200 sums alone gave a gamma law fitted by moments, whose (1 − α/3) quantile
    scattered with the Monte Carlo's draw (a location's rate 0.17–1.0 % for a designed 0.33 %, the
    same for every record of one length, whose noise draw is the same) and sat low on average (a
    gamma's tail is lighter than the sum's): 1.4 % false alarms per record designed 1 %.

    The noise is white unless ``densities`` gives each channel's one-sided PSD on the
    ``rfftfreq(n_samples, 1/fs)`` bins (:func:`residual_density`: the record's own noise
    spectrum). ``tones`` = (frequencies, powers) adds the lines a healthy machine carries:
    ``powers`` of shape (draws, channels, lines) in units of each line's lobe noise (a sinusoid,
    random phase, per line, of that power relative to the Monte Carlo noise:
    :func:`tone_scale`); each noise record takes one draw at random (a bootstrap over healthy
    baselines, :mod:`epicycle.diagnosis.baselines`). With either, each line's null differs (a
    carried line, a curved noise spectrum), the pooled law does not apply, and the quantile is
    the gamma law's fitted to the records' sums. The statistic normalises each line by its local
    noise floor, so the level of the noise does not matter (``benchmarks/bench_mismatch.py
    --noise`` measures the false-alarm rate on pink, red and resonant noise).
    """
    q = 1 - settings.false_alarm_rate / len(LOCATIONS)
    carried = tones is not None and tones[0].size > 0
    if densities is None and not carried:
        return pooled_null_thresholds(n_samples, fs, families, ff, resolution, n_channels, settings, masks)
    guard = guard_mask(np.fft.rfftfreq(n_samples, 1 / fs), families, ff, resolution)
    whole: dict[str, list[np.ndarray]] = {loc: [] for loc in LOCATIONS}
    own: dict[str, list[np.ndarray]] = {loc: [] for loc in LOCATIONS}
    for noise in null_noise(n_samples, fs, n_channels, settings, densities, tones):
        w, o = null_statistics(noise, fs, families, guard, masks)
        for loc in LOCATIONS:
            whole[loc].append(w[loc])
            own[loc].append(o[loc])
    return (
        {loc: gamma_quantile(np.concatenate(whole[loc]), q) for loc in LOCATIONS},
        {loc: gamma_quantile(np.concatenate(own[loc]), q) for loc in LOCATIONS},
    )


def null_noise(
    n_samples: int,
    fs: float,
    n_channels: int,
    settings: DiagnosisSettings,
    densities: Sequence[np.ndarray] | None = None,
    tones: tuple[np.ndarray, np.ndarray] | None = None,
) -> Iterator[np.ndarray]:
    """The Monte Carlo noise records of :func:`null_thresholds`, ``BATCH`` at a time, shape
    (records, channels, samples): ``settings.realizations`` of them from ``settings.seed``, white
    or of the channels' ``densities``, with the carried lines ``tones`` added (powers in units
    of each line's lobe noise, brought to the noise's units by :func:`tone_scale`). The same
    arguments give the same records, so that a second statistic can be read on the same null.

    Examples
    --------
    >>> s = DiagnosisSettings(realizations=30, seed=1)
    >>> [b.shape for b in null_noise(64, 100.0, 2, s)]
    [(25, 2, 64), (5, 2, 64)]
    """
    rng = np.random.default_rng(settings.seed)
    t = np.arange(n_samples) / fs
    carried = tones is not None and tones[0].size > 0
    if carried:  # to the Monte Carlo noise's units
        tones = (tones[0], np.asarray(tones[1]) * tone_scale(tones[0], n_samples, fs, n_channels, densities))
    for start in range(0, settings.realizations, BATCH):
        count = min(BATCH, settings.realizations - start)
        if densities is None:
            noise = rng.normal(size=(count, n_channels, n_samples))
        else:
            noise = np.stack([shaped_noise(rng, d, n_samples, fs, count) for d in densities], axis=1)
        if carried:
            noise += tone_records(rng, tones, t, count)
        yield noise


def pooled_null_thresholds(
    n_samples: int,
    fs: float,
    families: dict[str, np.ndarray],
    ff: dict[str, Any],
    resolution: float,
    n_channels: int,
    settings: DiagnosisSettings,
    masks: dict[str, np.ndarray],
) -> tuple[dict[str, float], dict[str, float]]:
    """:func:`null_thresholds` on white noise: the quantiles of the statistics' sums over pooled
    line values.

    Under "no defect" a location's statistic is a sum of its lines' noise-normalised lobe powers
    over the lines and the channels, each line's value ``R_i = a_i·w_i``: its lobe's power over the
    lobe's expected noise (``2·LOBE_BINS/n`` for unit-variance white noise), ``a_i``, times the
    expected noise over the floor's estimate of it, ``w_i``. Lines apart by more than
    ``CLUSTER_BINS`` share no DFT bin of their lobes, so the ``a_i`` are independent; on white noise
    they have one law, and the ``w_i`` (means of about 74 bins) vary little. The Monte Carlo's
    records give the law of ``R`` from every line of every record and channel (200 records of 2
    channels and 48 lines: 19 200 values, against 200 sums for a gamma fit), and a family's sum is
    convolved from it (:func:`pooled_sum_quantile`); a line met twice in a family (the sun's
    ``f_m + 3·f_d`` is its ``2·f_m − 3·f_d`` when ``f_m = 6·f_d``) or a cluster of lines sharing
    bins counts as one value times its lines (comonotone: conservative). Two terms the pooled law
    leaves out are added from the floors alone: lines within ``2·FLOOR_BINS`` share floor bins, and
    ``Cov(R_i, R_j) = E[a]²·Cov(w_i, w_j)`` (the lobes independent of each other and of the floors)
    joins the sum as a Gaussian of that variance (on a 20 s paper-rig record the planet's lines, 28
    bins apart, add 1.3 to a variance of 14.6; without it a location's rate was 4.6 % for 3.3 %);
    and each line's mean ``E[w_i]`` (a more guarded floor, fewer bins, a higher mean) shifts the
    sum from the pooled mean. The values are divided by the pooled mean of ``a`` (a ratio
    estimator: the Monte Carlo's error on the noise's mean power cancels; the thresholds of 10
    Monte Carlo draws then scatter ±0.4 % instead of ±3 %).
    """
    rng = np.random.default_rng(settings.seed)
    f = np.fft.rfftfreq(n_samples, 1 / fs)
    guard = guard_mask(f, families, ff, resolution)
    present = [v for v in families.values() if np.size(v)]
    lines = np.unique(np.concatenate(present)) if present else np.zeros(0)
    expected = 2 * LOBE_BINS / n_samples  # a lobe's noise power for unit-variance white noise
    values, lobes, weights = [], [], []
    for start in range(0, settings.realizations if lines.size else 0, BATCH):
        count = min(BATCH, settings.realizations - start)
        _, p = psd(rng.normal(size=(count, n_channels, n_samples)), fs)
        noise = np.maximum(lobe_noise(f, p, lines, guard), 1e-300).reshape(-1, lines.size)
        lobe = lobe_powers(f, p, lines).reshape(-1, lines.size)
        values.append(lobe / noise)  # the line statistics (line_statistics)
        lobes.append(lobe / expected)
        weights.append(expected / noise)  # the floors' part of each value, 1 on average
    if not values:
        inf = dict.fromkeys(LOCATIONS, math.inf)
        return inf, dict(inf)
    pool = np.concatenate(values) / np.mean(np.concatenate(lobes))  # the ratio estimator
    weights = np.concatenate(weights)
    floors = np.zeros((lines.size, lines.size))  # one record of one channel: no covariance to read
    if weights.shape[0] > 1:
        floors = np.cov(weights, rowvar=False).reshape(lines.size, lines.size)
    mean_floor = weights.mean(axis=0)  # each line's: more guarded lines, fewer free bins, higher
    column = line_bins(f, lines)
    q = 1 - settings.false_alarm_rate / len(LOCATIONS)

    def threshold(chosen: np.ndarray) -> float:
        if not np.size(chosen):
            return math.inf
        bins, counts = line_clusters(f, chosen)
        at = np.searchsorted(column, bins)  # each unit's column (the lines are sorted)
        near = np.abs(bins[:, None] - bins[None, :]) <= 2 * FLOOR_BINS + 1  # floors that share bins
        np.fill_diagonal(near, False)
        shared = float(np.sum(np.where(near, floors[np.ix_(at, at)], 0.0) * np.outer(counts, counts)))
        extra = n_channels * max(shared, 0.0)
        shift = n_channels * float(np.sum(counts * (mean_floor[at] - mean_floor.mean())))
        return shift + pooled_sum_quantile(pool, np.tile(counts, n_channels), q, extra_variance=extra)

    whole = {loc: threshold(np.asarray(families[loc])) for loc in LOCATIONS}
    own = {loc: threshold(np.asarray(families[loc])[masks[loc]]) for loc in LOCATIONS}
    return whole, own


def line_clusters(f: np.ndarray, lines: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The lines of a family grouped into independent units: each unit's first bin and how many
    lines it holds, the lines of a unit within ``CLUSTER_BINS`` bins of the next (their Hann lobes
    share DFT bins; the same line met twice is at 0 bins).

    Examples
    --------
    >>> f = np.arange(1000.0)
    >>> bins, counts = line_clusters(f, np.array([100.0, 300.0, 100.0, 303.0, 600.0]))
    >>> bins.tolist(), counts.tolist()
    ([100, 300, 600], [2, 2, 1])
    """
    b = np.sort(line_bins(f, np.asarray(lines, dtype=float)))
    starts = np.flatnonzero(np.r_[True, np.diff(b) > CLUSTER_BINS])
    return b[starts], np.diff(np.r_[starts, b.size])


def pooled_sum_quantile(
    values: np.ndarray, counts: np.ndarray, q: float, step: float = GRID_STEP, extra_variance: float = 0.0
) -> float:
    """The ``q`` quantile of ``Σ_j counts_j · R_j + G``, the ``R_j`` independent, each distributed
    as the sample ``values`` (non-negative), and ``G`` an independent zero-mean Gaussian of
    variance ``extra_variance``: the sample's histogram on a grid of ``step``, scaled by each count
    and convolved, and the Gaussian's characteristic function applied (scipy's FFT).

    Examples
    --------
    >>> from scipy.stats import gamma
    >>> x = np.random.default_rng(0).exponential(size=200_000)
    >>> round(pooled_sum_quantile(x, np.array([1, 1, 1]), 0.99), 1), round(float(gamma.ppf(0.99, 3)), 1)
    (8.4, 8.4)
    >>> round(pooled_sum_quantile(x, np.array([2]), 0.99), 1), round(float(2 * np.log(100)), 1)
    (9.2, 9.2)
    >>> z = np.zeros(10)   # a sum that is a Gaussian alone: its 97.5 % point, 1.96 σ
    >>> round(pooled_sum_quantile(z, np.array([1]), 0.975, extra_variance=4.0), 1)
    3.9
    """
    from scipy.fft import irfft, next_fast_len, rfft

    x = np.asarray(values, dtype=float).ravel()
    c = np.asarray(counts, dtype=int)
    k = np.rint(x / step).astype(int)
    pmf = np.bincount(k) / x.size
    spread = math.sqrt(np.sum(c**2) * x.var() + extra_variance)
    top = float(np.sum(c) * x.mean() + 40 * spread + c.max() * x.max())
    below = math.ceil(10 * math.sqrt(extra_variance) / step)  # the Gaussian's room below 0
    size = next_fast_len(int(top / step) + below + 2, real=True)
    spectrum = np.ones(size // 2 + 1, dtype=complex)
    for m, times in zip(*np.unique(c, return_counts=True), strict=True):
        scaled = np.zeros(size)
        np.add.at(scaled, np.minimum(np.arange(pmf.size) * m, size - 1), pmf)
        spectrum *= rfft(scaled) ** times
    if extra_variance > 0:  # room for the Gaussian's spread above the sum's top
        spectrum *= np.exp(-2 * (np.pi * np.arange(spectrum.size) / (size * step)) ** 2 * extra_variance)
    total = np.clip(np.roll(irfft(spectrum, size), below), 0.0, None)  # sums below 0 wrapped
    cdf = np.cumsum(total) / total.sum()
    return float((np.searchsorted(cdf, q) - below) * step)


def tone_records(
    rng: np.random.Generator, tones: tuple[np.ndarray, np.ndarray], t: np.ndarray, count: int
) -> np.ndarray:
    """``count`` records (count, channels, samples) of the sinusoids ``tones`` = (frequencies,
    powers of shape (draws, channels, lines)): each record takes one draw at random, each line a
    random phase; lines of zero power in every draw are skipped.

    Examples
    --------
    >>> t = np.arange(1000) / 100.0
    >>> x = tone_records(np.random.default_rng(0), (np.array([5.0]), np.full((1, 1, 1), 2.0)), t, 3)
    >>> x.shape, round(float(np.mean(x**2)), 2)   # a sinusoid of power 2 in each record
    ((3, 1, 1000), 2.0)
    """
    freqs, powers = np.asarray(tones[0], dtype=float), np.asarray(tones[1], dtype=float)
    keep = np.flatnonzero(powers.max(axis=(0, 1)) > 0)
    out = np.zeros((count, powers.shape[1], t.size))
    for i in range(count):
        amp = np.sqrt(2 * powers[rng.integers(powers.shape[0])][:, keep])  # (channels, lines)
        phase = rng.uniform(0, 2 * np.pi, keep.size)
        out[i] = amp @ np.cos(2 * np.pi * np.outer(freqs[keep], t) + phase[:, None])
    return out


def tone_scale(
    freqs: np.ndarray, n: int, fs: float, n_channels: int, densities: Sequence[np.ndarray] | None = None
) -> np.ndarray:
    """The noise power expected in the lobe of each line ``freqs`` (channels, lines) for the
    Monte Carlo noise of :func:`null_thresholds`: ``LOBE_BINS × density × fs/n``, the density
    ``densities[c]`` at the line's bin, or 2/fs (unit-variance white noise, one-sided). A tone
    measured at k times its lobe noise in a baseline is added to the null's noise at k times this
    (in the record's units it would be lost in unit-variance white noise).

    Examples
    --------
    >>> tone_scale(np.array([10.0]), 1000, 100.0, 2).tolist()     # 5 bins × 2/fs × fs/n
    [[0.01], [0.01]]
    """
    from epicycle.diagnosis.lines import LOBE_BINS, line_bins

    f = np.fft.rfftfreq(n, 1 / fs)
    if densities is None:
        return np.full((n_channels, np.size(freqs)), LOBE_BINS * 2.0 / n)
    idx = line_bins(f, np.asarray(freqs, dtype=float))
    return np.stack([LOBE_BINS * np.asarray(d)[idx] * fs / n for d in densities])


def residual_density(f: np.ndarray, p: np.ndarray, guard: np.ndarray) -> np.ndarray:
    """A record's own noise spectrum: its PSD ``p`` with the guarded bins (lines and mesh
    harmonics, ``guard``) left out: at each bin the mean log PSD of the free bins within
    ±``SHAPE_BINS`` (a normalised convolution, scipy.ndimage; bridged by interpolation where
    fewer than a quarter are free), brought back to a mean power (a periodogram bin is
    exponentially distributed: its log averages to log P − γ). It follows a slope, the
    decimation filter's edge, the spectrum's shape on scales of the noise floor's window and
    wider, not a line; every bin, a line's included, rests on as many free bins (bridging a
    guarded stretch from its two end bins biased the lines' noise up by the scatter of those
    bins). ``SHAPE_BINS`` is twice the floor's half-width: the statistic of a line only sees the
    shape within its floor window, and an estimate of that shape from one record scatters
    (about 1.3/√bins in log per bin); smoothed over 15 bins the null's mean statistic of a line
    scattered by ±26 % about the truth from record to record, which the threshold followed
    (docs/diagnosis.md), over 80 bins by ±5 %.

    Examples
    --------
    >>> f = np.arange(20000.0)
    >>> p = np.where(f < 10000, 1.0, 4.0) * np.random.default_rng(0).exponential(size=f.size)
    >>> guard = np.zeros(f.size, bool); guard[4998:5003] = True; p[5000] = 1e6   # a guarded line
    >>> d = residual_density(f, p, guard)
    >>> round(float(np.median(d[:9000])), 1), round(float(d[5000]), 1), round(float(np.median(d[11000:])), 1)
    (1.0, 1.0, 4.0)
    """
    from scipy.ndimage import uniform_filter1d

    p = np.asarray(p, dtype=float)
    free = (~np.asarray(guard, dtype=bool)).astype(float)
    free[0] = 0.0  # DC
    logp = np.log(np.maximum(p, 1e-300))
    width = 2 * SHAPE_BINS + 1  # normalised convolution: the mean log over the free bins near each bin
    count = uniform_filter1d(free, size=width, mode="nearest")
    total = uniform_filter1d(logp * free, size=width, mode="nearest")
    ok = count > 0.25
    smooth = np.interp(np.arange(p.size), np.flatnonzero(ok), total[ok] / count[ok])
    return np.exp(smooth + np.euler_gamma)


def shaped_noise(rng: np.random.Generator, density: np.ndarray, n: int, fs: float, count: int) -> np.ndarray:
    """``count`` Gaussian noise records of ``n`` samples at ``fs`` whose one-sided power spectral
    density is ``density`` (units²/Hz at ``np.fft.rfftfreq(n, 1/fs)``): white noise shaped in the
    frequency domain (scipy's FFT).

    Examples
    --------
    >>> f = np.fft.rfftfreq(4000, 1 / 100.0)
    >>> x = shaped_noise(np.random.default_rng(0), np.where(f < 25, 4.0, 1.0), 4000, 100.0, 50)
    >>> _, p = psd(x, 100.0)
    >>> round(float(p[:, 200:900].mean()), 1), round(float(p[:, 1200:1900].mean()), 1)
    (4.0, 1.0)
    """
    from scipy.fft import irfft, rfft

    spectrum = rfft(rng.normal(size=(count, n)), axis=-1) * np.sqrt(np.asarray(density) * fs / 2)
    return irfft(spectrum, n, axis=-1)
