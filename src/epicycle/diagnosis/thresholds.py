"""Detection thresholds under "no defect": Monte Carlo on Gaussian noise of the record's own spectral
shape, gamma fit."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from epicycle.diagnosis.lines import LOCATIONS, guard_mask, line_statistics
from epicycle.diagnosis.settings import DiagnosisSettings
from epicycle.signal import psd

SHAPE_BINS = 8  # half-width of the median that gives the noise's spectral shape
CHUNK_SAMPLES = 4_000_000  # noise samples drawn and transformed at once (32 MB)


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


def noise_shape(p: np.ndarray) -> np.ndarray:
    """The spectral shape of a record's noise: its PSD ``p`` median-filtered over ±``SHAPE_BINS``
    bins, then averaged over as many, scaled to mean 1. The median ignores a line (its 5-bin
    lobe) but follows a slope: the decimation filter's edge, a low-frequency floor, the leakage
    skirt of a strong mesh line, all of which set the floors the statistic divides by.

    Examples
    --------
    >>> p = np.r_[np.ones(500), 4 * np.ones(500)]
    >>> p[250] = 1e6  # a line
    >>> s = noise_shape(p)
    >>> round(float(s[250] / s[100]), 3), round(float(s[900] / s[100]), 3)
    (1.0, 4.0)
    """
    from scipy.ndimage import median_filter, uniform_filter1d

    width = 2 * SHAPE_BINS + 1
    smooth = median_filter(np.asarray(p, dtype=float), size=width, mode="nearest")
    smooth = uniform_filter1d(smooth, size=width, mode="nearest")  # less scatter, same slope
    smooth = np.maximum(smooth, 1e-12 * max(float(smooth.max()), 1e-300))
    return smooth / smooth.mean()


def null_thresholds(
    n_samples: int,
    fs: float,
    families: dict[str, np.ndarray],
    ff: dict[str, Any],
    resolution: float,
    shapes: list[np.ndarray],
    settings: DiagnosisSettings,
    masks: dict[str, np.ndarray],
) -> tuple[dict[str, float], dict[str, float]]:
    """Each location's threshold: the (1 − α/3) quantile of its statistic on Gaussian noise of the
    record's own spectral shape.

    ``settings.realizations`` noise records of ``n_samples`` at ``fs`` (one channel per entry of
    ``shapes``, summed as the record's channels are; each channel's noise has the power spectral
    shape ``shapes[i]`` on the ``rfftfreq(n_samples)`` bins, see :func:`noise_shape`) give the
    statistic's values; a gamma distribution
    fitted to them by moments gives the quantile (Bonferroni over the three locations). Returned
    for the whole family (detection) and for its lines in ``masks`` (location), from the same
    noise; the guard is that of ``families`` (see :func:`epicycle.diagnosis.lines.guard_mask`).
    """
    rng = np.random.default_rng(settings.seed)
    stats = {loc: np.zeros(settings.realizations) for loc in LOCATIONS}
    own = {loc: np.zeros(settings.realizations) for loc in LOCATIONS}
    guard = guard_mask(np.fft.rfftfreq(n_samples, 1 / fs), families, ff, resolution)
    chunk = max(1, min(settings.realizations, int(CHUNK_SAMPLES // max(n_samples, 1))))
    for start in range(0, settings.realizations, chunk):
        rows = slice(start, min(start + chunk, settings.realizations))
        for shape in shapes:
            white = np.fft.rfft(rng.normal(size=(rows.stop - rows.start, n_samples)), axis=-1)
            fr, p = psd(np.fft.irfft(white * np.sqrt(shape), n=n_samples, axis=-1), fs)
            for loc in LOCATIONS:
                if families[loc].size:
                    line = line_statistics(fr, p, families[loc], guard)
                    stats[loc][rows] += np.sum(line, axis=-1)
                    own[loc][rows] += np.sum(line[:, masks[loc]], axis=-1)
    q = 1 - settings.false_alarm_rate / len(LOCATIONS)
    return (
        {loc: gamma_quantile(stats[loc], q) for loc in LOCATIONS},
        {loc: gamma_quantile(own[loc], q) for loc in LOCATIONS},
    )
