"""The planet's weighted comb statistic of a stator record (``epicycle.diagnosis.stator_statistic``).

* Its null holds: on noise shaped like a turbine's stator record (a floor rising as order², the
  wind's fluctuations below order 15), each record's weights from its own spectrum and its
  threshold from the Monte Carlo with the same weights, the planet alarms at its designed rate
  within the binomial's 99.9 % bounds; with the equal-weight null's threshold the same statistic
  alarms far above it (the test can fail).
* A record whose planet comb has the shape a spall gives a turbine's stator record (line amplitude
  ∝ 1/order, docs/generator.md) at the level measured there at 20 dB is detected and located by
  the stator statistic, and not by the default family's equal-weight statistic, which a record
  under a DC current's channel name still gets (the DC path is unchanged).
* The refusal's mesh-line check reads a stator record's Park frequency over its running median,
  so that the phase noise's f² rise is not taken for the strongest line
  (``applicability.as_line_spectrum``).

Records are synthetic; the first two in the carrier-angle domain (12 carrier revolutions at 560 samples per
revolution, the resolution of a 60 s record at 16 m/s), on ``nrel-5mw-pmsg``'s gear set.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.stats import binom

from epicycle import load_preset
from epicycle.diagnosis import DiagnosisSettings
from epicycle.diagnosis.analysis import analyse
from epicycle.diagnosis.lines import guard_mask, line_families, line_statistics
from epicycle.diagnosis.stator import STATOR_SIGNAL
from epicycle.diagnosis.stator_statistic import (
    planet_comb,
    stator_weights,
    weighted_null_thresholds,
    weighted_statistics,
)
from epicycle.diagnosis.thresholds import null_thresholds
from epicycle.io import Recording
from epicycle.signal import psd

SPR, REVS = 560, 12  # samples per carrier revolution (below 4 × the band: no decimation), revolutions
N = SPR * REVS
F_P = 56 / 17  # nrel-5mw's planet defect order (f_m / Z_p)


@pytest.fixture(scope="module")
def config():
    return load_preset("nrel-5mw-pmsg")


def stator_noise(rng: np.random.Generator, count: int) -> np.ndarray:
    """Noise records shaped like a turbine's Park frequency: a floor ∝ (order/30)² (white phase
    noise, differentiated) plus the wind's fluctuations, 10⁴ above it at order 3 and falling as
    order⁻⁴."""
    gain = np.sqrt(shape(np.fft.rfftfreq(N, 1 / SPR)))
    return np.fft.irfft(np.fft.rfft(rng.normal(size=(count, N)), axis=-1) * gain, N, axis=-1)


def shape(f: np.ndarray) -> np.ndarray:
    """The noise's density over unit white noise's at carrier orders ``f``."""
    return (f / 30) ** 2 + 1e4 * (3 / np.maximum(f, 0.5)) ** 4


def test_weighted_null_holds_its_rate(config):
    settings = DiagnosisSettings(false_alarm_rate=0.09, realizations=80)  # 0.03 per location
    resolution = 1 / REVS
    families, ff = line_families(config, 1.0, SPR, resolution, settings)
    families["planet"] = planet_comb(families, ff, 2.6 * ff["mesh"], resolution)
    f = np.fft.rfftfreq(N, 1 / SPR)
    guard = guard_mask(f, families, ff, resolution)
    masks = {k: np.ones(v.size, bool) for k, v in families.items()}
    equal, _ = null_thresholds(N, SPR, families, ff, resolution, 1, settings, masks)
    rng = np.random.default_rng(3)
    trials, weighted_alarms, equal_alarms = 150, 0, 0
    for x in stator_noise(rng, trials):
        spectra = {STATOR_SIGNAL: psd(x, SPR)}
        weights = stator_weights(spectra, families, guard)
        line = weighted_statistics(*spectra[STATOR_SIGNAL], families["planet"], guard, weights["planet"][0])
        own, _ = weighted_null_thresholds(N, SPR, families, ff, resolution, settings, masks, weights)
        stat = float(np.sum(line))
        weighted_alarms += stat > own["planet"]
        equal_alarms += stat > equal["planet"]
    rate = settings.false_alarm_rate / 3
    low, high = binom.ppf(0.0005, trials, rate), binom.ppf(0.9995, trials, rate)
    # measured 9 of 150 (4.5 expected); in 600 trials 18 (18 expected)
    assert low <= weighted_alarms <= high, (weighted_alarms, low, high)
    assert equal_alarms > high, (equal_alarms, high)  # measured 26 (over 13): the weights' spread


def comb_record(config, name: str, seed: int = 5, snr: float = 2.0) -> Recording:
    """Stator-like noise with a planet comb, line amplitude ∝ 1/order, the comb's 10th line at
    ``snr`` × its lobe noise (a 20 µm spall on nrel-5mw-turbine at 16 m/s and 20 dB: 2.2)."""
    theta = 2 * np.pi * np.arange(N) / SPR
    x = stator_noise(np.random.default_rng(seed), 1)[0]
    floor = float(shape(np.array([10 * F_P]))[0]) * 2 / SPR  # the density at order 10·f_p (one-sided)
    amp10 = np.sqrt(2 * snr * 5 * floor / REVS)  # a sinusoid's power A²/2 = snr × the lobe's noise
    for k in range(1, 45):
        if k % 17:
            x = x + amp10 * 10 / k * np.cos(k * F_P * theta + 0.7 * k)
    return Recording("comb", float(SPR), {name: x}, theta)


@pytest.mark.parametrize("seed", [5, 8])
def test_comb_found_and_located_by_the_stator_statistic_only(config, seed):
    settings = DiagnosisSettings(realizations=200)
    stator = analyse(comb_record(config, STATOR_SIGNAL, seed), config, settings, 1.0, indicators=False)
    dc = analyse(comb_record(config, "generator_current", seed), config, settings, 1.0, indicators=False)
    ratio = {loc: stator.statistics[loc] / stator.thresholds[loc] for loc in stator.statistics}
    own = {loc: stator.own_statistics[loc] / stator.own_thresholds[loc] for loc in stator.statistics}
    assert ratio["planet"] > 1.3, ratio  # measured 1.67 (seed 5), 2.85 (seed 8)
    assert max(own, key=own.get) == "planet", own
    assert dc.statistics["planet"] < 0.95 * dc.thresholds["planet"]  # measured 0.85, 0.80
    # the DC path is the default family's equal-weight sum, and the stator path changes only the planet's
    families, _ = line_families(config, 1.0, SPR, 1 / REVS, settings)
    assert np.array_equal(dc.families["planet"], families["planet"])
    f, p = dc.spectra["generator_current"]
    plain = line_statistics(f, p, families["planet"], dc.guard())
    assert dc.statistics["planet"] == pytest.approx(float(np.sum(plain)), rel=1e-12)
    for loc in ("sun", "ring"):
        assert np.array_equal(stator.families[loc], dc.families[loc])
    assert stator.families["planet"].size > 2 * families["planet"].size


def stator_mesh_record(amplitude: float, seed: int) -> Recording:
    """60 s of phase currents at 200 Hz, carrier at 0.151 Hz (8 m/s), a phase modulation of
    ``amplitude`` rad at the mesh line the model expects (3 f_mesh, 25.4 Hz), white noise 20 dB
    below a 0.2 % ripple of i_q (``stator_current_noise``), as the diagnosis receives it."""
    from epicycle.diagnosis.stator import STATOR_PHASES, electrical_turns_per_carrier_turn, stator_record
    from epicycle.diagnosis.stator_noise import stator_current_noise

    pmsg = load_preset("nrel-5mw-pmsg")
    fs, f_c = 200.0, 0.151
    t = np.arange(int(60 * fs)) / fs
    theta_c = 2 * np.pi * f_c * t
    theta_e = electrical_turns_per_carrier_turn(pmsg) * theta_c + amplitude * np.sin(3 * 56 * theta_c)
    iq = 1000.0 * (1 + 0.002 * np.sin(2 * np.pi * 3.0 * t))
    phases = {k: iq * np.cos(theta_e - n * 2 * np.pi / 3) for n, k in enumerate(STATOR_PHASES)}
    noisy = stator_current_noise(phases, fs, 20.0, np.random.default_rng(seed), pmsg)
    return stator_record(Recording("mesh", fs, noisy), pmsg)


def test_mesh_line_check_reads_a_stator_record_by_prominence(config, monkeypatch):
    """The refusal's mesh-line check (``applicability.mesh_line_misfit``) reads the Park frequency
    over its running median (``as_line_spectrum``): a mesh line 10–15 dB over the noise around it
    is then the strongest line of 0.25–2.5 × its order, and passes; read as it is, the phase
    noise's f² rise put the strongest bin at the band's top and the record was refused (as 8 m/s
    turbine records at 20 dB below the ripple were). Noise alone is still refused."""
    from epicycle.diagnosis import applicability

    settings = DiagnosisSettings()
    records = [stator_mesh_record(1e-5, seed) for seed in (0, 1)]
    assert [applicability.mesh_line_misfit(r, config, 0.151, settings) for r in records] == [None, None]
    noise = applicability.mesh_line_misfit(stator_mesh_record(0.0, 0), config, 0.151, settings)
    assert noise is not None and "not found" in noise
    monkeypatch.setattr(applicability, "as_line_spectrum", lambda name, f, p: (f, p))  # as it is
    for r in records:
        assert "not found" in applicability.mesh_line_misfit(r, config, 0.151, settings)
