"""Severity under model mismatch: the model-form part of the interval, the shape-independent TE area,
and the detection threshold on coloured noise (issue 11 items 2 and 3)."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import noisy

from epicycle import load_preset, simulate
from epicycle.config import Spall
from epicycle.diagnosis import DiagnosisResult, DiagnosisSettings, analyse, diagnose
from epicycle.diagnosis.uncertainty import te_area_of
from epicycle.io import Recording

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
from mismatch import mismatched_defect


@pytest.fixture(scope="module")
def paper():
    return load_preset("paper", {"solver.initial_state": "operating_point"})


def test_model_form_interval_covers_a_stiffer_machine_where_the_noise_interval_does_not(paper):
    """A softer mesh (2·10⁷ N/m) puts the mesh modes in the family's band, so the machine's
    stiffness matters: the record comes from a machine 20 % stiffer than its configuration (a
    10° sun spall of 4 µm, 40 dB). The noise-only interval is narrow and misses the true depth
    (measured [3.65, 3.76] µm); the interval with the model-form part covers it (measured [3.10,
    4.44] µm) without being useless (narrower than ±40 %)."""
    k = 2e7
    nominal = paper.with_overrides({"mesh.sun_stiffness": k, "mesh.ring_stiffness": k})
    machine = nominal.with_overrides({"mesh.sun_stiffness": 1.2 * k, "mesh.ring_stiffness": 1.2 * k})
    depth = 4e-6
    run = simulate(machine.with_defects(Spall(gear="sun", tooth=3, depth=depth)), 30.0, 2000.0)
    res = diagnose(noisy(run, np.random.default_rng(4), snr=40.0), nominal)
    assert res.location == "sun"
    n_lo, n_hi = res.severity_noise_interval
    lo, hi = res.severity_interval
    assert not n_lo <= depth <= n_hi, (n_lo, n_hi)
    assert lo <= depth <= hi, (lo, hi)
    assert (hi - lo) / res.severity < 0.8
    assert res.as_dict()["severity_noise_interval"] == [n_lo, n_hi]


def test_te_area_is_the_same_for_a_spall_and_a_pit_of_the_same_area(paper, tmp_path):
    """A 10° raised-cosine planet spall and a 14° half-sine pit (a profile defect) with the same
    transmission-error area: the reported TE areas agree (measured within 3 %) and each interval
    covers the truth, while the equivalent depths differ by half (the pit's wider pulse puts less
    power on the mesh sidebands)."""
    spall = Spall(gear="planet", planet=1, flank="sun", tooth=1, depth=30e-6)
    area = te_area_of(spall, paper)
    pit = mismatched_defect("planet", 1e-6, "pit", np.random.default_rng(0), tmp_path)
    pit = pit.model_copy(update={"scale": area / te_area_of(pit, paper)})
    assert te_area_of(pit, paper) == pytest.approx(area, rel=1e-9)
    results = []
    for defect in (spall, pit):
        run = simulate(paper.with_defects(defect), 30.0, 2000.0)
        res = diagnose(noisy(run, np.random.default_rng(5)), paper)
        assert res.location == "planet"
        lo, hi = res.te_area_interval
        assert lo <= area <= hi, (lo, area, hi)
        results.append(res)
    a, b = results
    assert b.te_area == pytest.approx(a.te_area, rel=0.15)
    assert a.te_area == pytest.approx(area, rel=0.15)
    assert b.severity < 0.7 * a.severity  # the equivalent depth depends on the shape
    again = DiagnosisResult.from_dict(a.as_dict())
    assert again.te_area == a.te_area and again.te_area_interval == a.te_area_interval
    assert "Transmission-error area per engagement" in a.to_markdown()


def resonant(rng, n: int, fs: float, f_r: float) -> np.ndarray:
    """Unit-variance Gaussian noise with a 15 dB resonance 3 Hz wide at ``f_r`` on a white floor."""
    f = np.fft.rfftfreq(n, 1 / fs)
    gain = np.sqrt(1 + 10**1.5 / (1 + ((f - f_r) / 1.5) ** 2))
    x = np.fft.irfft(np.fft.rfft(rng.normal(size=n)) * gain, n)
    return x / np.std(x)


def test_threshold_keeps_its_false_alarm_rate_on_resonant_noise(paper):
    """The statistic divides each line's power by its local floor (±40 bins), so a smooth coloured
    noise hardly changes its distribution; a resonance as narrow as the floor window (3 Hz, 15 dB,
    centred between the planet's and the ring's mesh sidebands) is the hard case, the floor under
    the peak's lines being lower than at them. The white-noise threshold for α = 0.1 keeps its rate
    on 150 healthy records with such noise: binomial(150, 0.1) has 99.9 % of its outcomes in [4,
    29]."""
    run = simulate(paper, 20.0, 2000.0)
    f_m = paper.gear_set.ring_teeth * float(np.mean(run["carrier_speed"])) / (2 * math.pi)
    rng = np.random.default_rng(77)

    def record():
        chans = {}
        for k in ("motor_current", "generator_current"):
            sigma = np.std(run[k]) / 10
            chans[k] = run[k] + sigma * resonant(rng, run[k].size, run.fs, 0.95 * f_m)
        return Recording("resonant", run.fs, chans)

    settings = DiagnosisSettings(false_alarm_rate=0.1, realizations=400, seed=12)
    first = analyse(record(), paper, settings)
    given = dict(carrier_hz=first.carrier_hz, thresholds=first.thresholds, families=first.families)
    alarms, trials = 0, 150
    for _ in range(trials):
        a = analyse(record(), paper, settings, **given)
        alarms += any(a.statistics[loc] > a.thresholds[loc] for loc in a.statistics)
    assert 4 <= alarms <= 29, alarms
