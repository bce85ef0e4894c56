"""The record-shaped null (``DiagnosisSettings(null_noise="record")``) keeps its designed
false-alarm rate on coloured noise (issue 11 item 2), and the default white null too.

Pure noise records (no simulation: the statistic and the Monte Carlo threshold of
:mod:`epicycle.diagnosis.thresholds` on three families of lines of a paper-rig-like spectrum,
one channel), each threshold built from *one* record, as the diagnosis builds it, and applied to
fresh records. The count over ``FIRST`` × ``FRESH`` trials is bounded by the binomial's 99.9 %
point at the designed rate (a correct threshold is below it with probability ≥ 0.999) and from
below (a threshold that never alarms is no calibration either).
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.stats import binom

from epicycle.diagnosis import DiagnosisSettings
from epicycle.diagnosis.lines import LOCATIONS, guard_mask, line_statistics
from epicycle.diagnosis.thresholds import null_thresholds, residual_density
from epicycle.signal import psd

FS, N = 1000.0, 6000  # 6 s at 1 kHz: 0.167 Hz bins
MESH = 120.0
FAMILIES = {  # paper-rig-like families (Hz): harmonics of the defect and sidebands of two mesh harmonics
    "sun": np.array([20.3, 40.6, 60.9, 81.2, 101.5, 182.7, 223.3, 263.9]),
    "planet": np.array([7.2, 14.3, 111.0, 118.2, 125.4, 132.6, 232.8, 240.0, 247.2, 254.4]),
    "ring": np.array([4.2, 8.4, 12.6, 16.8, 113.4, 126.0, 130.2, 134.4, 235.2, 247.8, 256.2]),
}
FAR = 0.05
FIRST, FRESH = 8, 250  # records a threshold is built from, fresh records each is applied to


def coloured(rng: np.random.Generator, count: int, kind: str) -> np.ndarray:
    """``count`` records of Gaussian noise: 1/f, 1/f², or band-limited to 0.75–1.75 of the mesh
    frequency by edges of order 8 with a floor 30 dB down."""
    f = np.fft.rfftfreq(N, 1 / FS)
    gain = {
        "pink": 1 / np.sqrt(np.maximum(f, 0.5)),
        "red": 1 / np.maximum(f, 0.5),
        "band": 1 / np.sqrt(1 + ((f - 1.25 * MESH) / (0.5 * MESH)) ** 16) + 0.03,
    }[kind]
    return np.fft.irfft(np.fft.rfft(rng.normal(size=(count, N)), axis=-1) * gain, N, axis=-1)


def false_alarms(kind: str, null_noise: str, seed: int = 1) -> int:
    """Alarms (any location over its threshold) on ``FIRST`` × ``FRESH`` healthy records."""
    rng = np.random.default_rng(seed)
    f = np.fft.rfftfreq(N, 1 / FS)
    resolution = FS / N
    ff = {"mesh": MESH}
    guard = guard_mask(f, FAMILIES, ff, resolution)
    masks = {loc: np.ones(v.size, dtype=bool) for loc, v in FAMILIES.items()}
    settings = DiagnosisSettings(false_alarm_rate=FAR, realizations=200, null_noise=null_noise)
    count, thresholds = 0, None
    for _ in range(FIRST):
        first = coloured(rng, 1, kind)[0]
        if null_noise == "record":
            densities = [residual_density(*psd(first, FS), guard)]
            thresholds, _ = null_thresholds(N, FS, FAMILIES, ff, resolution, 1, settings, masks, densities)
        elif thresholds is None:  # the white null's threshold does not depend on the record
            thresholds, _ = null_thresholds(N, FS, FAMILIES, ff, resolution, 1, settings, masks)
        _, p = psd(coloured(rng, FRESH, kind), FS)
        hit = np.zeros(FRESH, dtype=bool)
        for loc in LOCATIONS:
            hit |= line_statistics(f, p, FAMILIES[loc], guard).sum(axis=-1) > thresholds[loc]
        count += int(hit.sum())
    return count


@pytest.mark.parametrize("kind", ["pink", "band"])
def test_the_record_shaped_null_keeps_its_rate_on_coloured_noise(kind):
    """2000 trials at α = 0.05: binomial(2000, 0.05) is ≤ 131 with probability 0.999. With the
    record's shape smoothed over ±15 bins (SHAPE_BINS before the fix: the shape scattered within
    each line's ±40-bin floor window and the threshold followed it) the count was 150 on 1/f
    noise and 159 band-limited; over ±80 bins it is 76 and 120 (the white null: 73 and 58, on
    the band-limited noise conservative where the record's null is not)."""
    trials = FIRST * FRESH
    count = false_alarms(kind, "record")
    assert 0.3 * FAR * trials <= count <= binom.ppf(0.999, trials, FAR), count


def test_the_white_null_keeps_its_rate_on_red_noise():
    """The default null on 1/f² noise: each line's statistic is divided by its local floor, so a
    spectrum smooth over the floor's window does not matter (and a slope only lowers a line's
    statistic: the window's mean power exceeds the power at its centre)."""
    trials = FIRST * FRESH
    count = false_alarms("red", "white")
    assert 0.3 * FAR * trials <= count <= binom.ppf(0.999, trials, FAR), count


def test_the_baselines_null_carries_a_weak_machine_tone():
    """A tone the model lacks on a sun line, 5× its lobe noise (±20 % and a random phase from
    record to record), in records of noise σ = 0.01: the null from 3 baselines adds it to the
    white Monte Carlo noise at its measured ratio to the lobe noise and keeps α = 0.05 on 300
    fresh records (binomial: ≤ 27 with probability 0.999). Added in units² to unit-variance
    noise, as before, it was lost there and 173 of 300 records alarmed."""
    from types import SimpleNamespace

    from epicycle.diagnosis.baselines import baseline_tones

    rng = np.random.default_rng(2)
    f = np.fft.rfftfreq(N, 1 / FS)
    resolution, ff, sigma = FS / N, {"mesh": MESH}, 0.01
    guard = guard_mask(f, FAMILIES, ff, resolution)
    masks = {loc: np.ones(v.size, dtype=bool) for loc, v in FAMILIES.items()}
    line = FAMILIES["sun"][4]
    power = 5 * 10 * sigma**2 / N  # 5 × the lobe noise of white noise of variance σ² (5 bins × 2σ²/n)
    t = np.arange(N) / FS

    def records(count):
        amp = np.sqrt(2 * power) * rng.uniform(0.8, 1.2, (count, 1))
        tone = amp * np.cos(2 * np.pi * line * t + rng.uniform(0, 2 * np.pi, (count, 1)))
        return sigma * rng.normal(size=(count, N)) + tone

    def framed(x):  # what baseline_tones reads of a baseline's analysis
        return SimpleNamespace(spectra={"current": psd(x, FS)}, guard=lambda: guard)

    lines, powers, strong = baseline_tones([framed(x) for x in records(3)], FAMILIES, ["current"])
    assert not strong.any() and np.isclose(lines[powers.max(axis=(0, 1)) > 0], line).all()
    settings = DiagnosisSettings(false_alarm_rate=FAR, realizations=300)
    thresholds, _ = null_thresholds(
        N, FS, FAMILIES, ff, resolution, 1, settings, masks, tones=(lines, powers)
    )
    _, p = psd(records(300), FS)
    hit = np.zeros(300, dtype=bool)
    for loc in LOCATIONS:
        hit |= line_statistics(f, p, FAMILIES[loc], guard).sum(axis=-1) > thresholds[loc]
    assert 3 <= hit.sum() <= binom.ppf(0.999, 300, FAR), hit.sum()
