"""Detection thresholds under "no defect": Monte Carlo on Gaussian noise (white, or shaped like the
record's own residual spectrum), optionally with the lines a healthy machine carries, gamma fit."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from epicycle.diagnosis.lines import FLOOR_BINS, LOCATIONS, guard_mask, line_statistics
from epicycle.diagnosis.settings import DiagnosisSettings
from epicycle.signal import psd

BATCH = 25  # noise records per batch (memory: BATCH × channels × samples floats)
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
    each, summed as the record's channels are) give the statistic's values; a gamma distribution
    fitted to them by moments gives the quantile (Bonferroni over the three locations). Returned
    for the whole family (detection) and for its lines in ``masks`` (location), from the same
    noise; the guard is that of ``families`` (see :func:`epicycle.diagnosis.lines.guard_mask`).

    The noise is white unless ``densities`` gives each channel's one-sided PSD on the
    ``rfftfreq(n_samples, 1/fs)`` bins (:func:`residual_density`: the record's own noise
    spectrum). ``tones`` = (frequencies, powers) adds the lines a healthy machine carries:
    ``powers`` of shape (draws, channels, lines) in units of each line's lobe noise (a sinusoid,
    random phase, per line, of that power relative to the Monte Carlo noise:
    :func:`tone_scale`); each noise record takes one draw at random (a bootstrap over healthy
    baselines, :mod:`epicycle.diagnosis.baselines`). The statistic normalises each line by its local noise
    floor, so the level of the noise does not matter (``benchmarks/bench_mismatch.py --noise``
    measures the false-alarm rate on pink, red and resonant noise).
    """
    rng = np.random.default_rng(settings.seed)
    guard = guard_mask(np.fft.rfftfreq(n_samples, 1 / fs), families, ff, resolution)
    whole: dict[str, list[np.ndarray]] = {loc: [] for loc in LOCATIONS}
    own: dict[str, list[np.ndarray]] = {loc: [] for loc in LOCATIONS}
    t = np.arange(n_samples) / fs
    if tones is not None and tones[0].size:  # to the Monte Carlo noise's units
        tones = (tones[0], np.asarray(tones[1]) * tone_scale(tones[0], n_samples, fs, n_channels, densities))
    for start in range(0, settings.realizations, BATCH):
        count = min(BATCH, settings.realizations - start)
        if densities is None:
            noise = rng.normal(size=(count, n_channels, n_samples))
        else:
            noise = np.stack([shaped_noise(rng, d, n_samples, fs, count) for d in densities], axis=1)
        if tones is not None and tones[0].size:
            noise += tone_records(rng, tones, t, count)
        w, o = null_statistics(noise, fs, families, guard, masks)
        for loc in LOCATIONS:
            whole[loc].append(w[loc])
            own[loc].append(o[loc])
    q = 1 - settings.false_alarm_rate / len(LOCATIONS)
    return (
        {loc: gamma_quantile(np.concatenate(whole[loc]), q) for loc in LOCATIONS},
        {loc: gamma_quantile(np.concatenate(own[loc]), q) for loc in LOCATIONS},
    )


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
