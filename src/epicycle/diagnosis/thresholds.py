"""Detection thresholds under "no defect": Monte Carlo on Gaussian noise, gamma fit."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from epicycle.diagnosis.lines import LOCATIONS, guard_mask, line_statistics
from epicycle.diagnosis.settings import DiagnosisSettings
from epicycle.signal import psd

BATCH = 25  # noise records per batch (memory: BATCH × channels × samples floats)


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
) -> tuple[dict[str, float], dict[str, float]]:
    """Each location's threshold: the (1 − α/3) quantile of its statistic on white Gaussian noise.

    ``settings.realizations`` noise records of ``n_samples`` at ``fs`` (``n_channels`` channels
    each, summed as the record's channels are) give the statistic's values; a gamma distribution
    fitted to them by moments gives the quantile (Bonferroni over the three locations). Returned
    for the whole family (detection) and for its lines in ``masks`` (location), from the same
    noise; the guard is that of ``families`` (see :func:`epicycle.diagnosis.lines.guard_mask`).
    The statistic normalises each line by its local noise floor, so the level of the noise does
    not matter, and a smooth coloured noise hardly does (``benchmarks/bench_diagnosis.py --noise``
    measures the false-alarm rate on pink, red and resonant noise).
    """
    rng = np.random.default_rng(settings.seed)
    guard = guard_mask(np.fft.rfftfreq(n_samples, 1 / fs), families, ff, resolution)
    whole: dict[str, list[np.ndarray]] = {loc: [] for loc in LOCATIONS}
    own: dict[str, list[np.ndarray]] = {loc: [] for loc in LOCATIONS}
    for start in range(0, settings.realizations, BATCH):
        count = min(BATCH, settings.realizations - start)
        w, o = null_statistics(rng.normal(size=(count, n_channels, n_samples)), fs, families, guard, masks)
        for loc in LOCATIONS:
            whole[loc].append(w[loc])
            own[loc].append(o[loc])
    q = 1 - settings.false_alarm_rate / len(LOCATIONS)
    return (
        {loc: gamma_quantile(np.concatenate(whole[loc]), q) for loc in LOCATIONS},
        {loc: gamma_quantile(np.concatenate(own[loc]), q) for loc in LOCATIONS},
    )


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
