"""The default (white) null's thresholds keep their designed false-alarm rate for *every* draw of
the Monte Carlo, with a line met twice in a family (issue 11: healthy machines alarmed at 4.9 %
against a designed 1 %).

Pure white-noise records, no simulation. A sun-like family of lines on a lattice, four met twice
(on the paper rig the sun's ``f_m + 3·f_d`` is its ``2·f_m − 3·f_d``, since ``f_m = 6·f_d``), and
a planet-like family of distinct lines, one channel. Thresholds from ten Monte Carlo draws
(``DiagnosisSettings.seed``; the diagnosis uses one draw for every record of one length) are applied
to the same 30 000 fresh records. A correct threshold puts the count of each draw within the
binomial's spread at the designed per-location rate α/3 (the fresh records' own scatter, ±6 %,
plus the Monte Carlo's); the mean over the draws within the binomial's 99.9 % interval. A gamma
law fitted to the 200 sums (before) gave draws at 0.59–2.35 × the designed rate, 1.31 × and 1.22
× on average.
"""

from __future__ import annotations

import numpy as np
from scipy.stats import binom

from epicycle.diagnosis import DiagnosisSettings
from epicycle.diagnosis.lines import guard_mask
from epicycle.diagnosis.thresholds import null_statistics, null_thresholds

FS, N = 1000.0, 2000  # 2 s at 1 kHz: 0.5 Hz bins
STEP = 50.0  # lattice of the lines, Hz: 100 bins, wider than a floor's ±40
FAMILIES = {
    "sun": np.array([STEP * k for k in range(1, 9)] + [STEP * k for k in (2, 4, 6, 8)]),
    "planet": np.array([STEP * (k + 0.45) for k in range(1, 9)]),
    "ring": np.zeros(0),
}
FAR = 0.03  # 1 % per location
FRESH, DRAWS = 30_000, 10


def test_every_monte_carlo_draw_keeps_the_designed_rate():
    resolution = FS / N
    ff = {"mesh": 1e6}  # no mesh harmonic in the band
    masks = {loc: np.ones(v.size, dtype=bool) for loc, v in FAMILIES.items()}
    guard = guard_mask(np.fft.rfftfreq(N, 1 / FS), FAMILIES, ff, resolution)
    rng = np.random.default_rng(99)
    fresh = {"sun": [], "planet": []}
    for _ in range(FRESH // 500):
        whole, _ = null_statistics(rng.normal(size=(500, 1, N)), FS, FAMILIES, guard, masks)
        for loc in fresh:
            fresh[loc].append(whole[loc])
    fresh = {loc: np.concatenate(v) for loc, v in fresh.items()}
    rate = FAR / 3
    counts = {loc: [] for loc in fresh}
    for seed in range(DRAWS):
        settings = DiagnosisSettings(false_alarm_rate=FAR, seed=seed)
        thresholds, own = null_thresholds(N, FS, FAMILIES, ff, resolution, 1, settings, masks)
        assert np.isinf(thresholds["ring"]) and thresholds == own  # no lines: never alarms
        for loc in fresh:
            counts[loc].append(int(np.sum(fresh[loc] > thresholds[loc])))
    lo, hi = binom.ppf([0.0005, 0.9995], FRESH, rate)
    for loc, c in counts.items():
        assert lo <= np.mean(c) <= hi, (loc, c, lo, hi)
        # each draw: within half and 1.5 times the designed count (the fresh records' 99.9 %
        # interval is ±19 %, the Monte Carlo's own spread about as much)
        assert 0.5 * rate * FRESH <= min(c) and max(c) <= 1.5 * rate * FRESH, (loc, c)
