"""The equivalent-spall fit has no bias of its own: on noise-free records of the configured
machine (the record and the fit's model one machine, the defect on another tooth and planet than
the fit's equivalent spall), the fitted depth is the true depth to a fraction of a per cent —
when the fit's model runs are shorter than the record, and when the spall is deep enough that the
model departs from power ∝ depth² (issue 11: a bias the model-form interval would otherwise have to
cover on every machine)."""

from __future__ import annotations

import numpy as np
import pytest

from epicycle import load_preset, simulate
from epicycle.config import Spall
from epicycle.diagnosis import DiagnosisSettings, diagnose
from epicycle.io import Recording


@pytest.fixture(scope="module")
def paper():
    return load_preset("paper", {"solver.initial_state": "operating_point"})


def clean(run) -> Recording:
    """The record's two currents with noise 80 dB below their ripple: the detection needs a floor."""
    rng = np.random.default_rng(0)
    ch = {
        k: run[k] + 1e-4 * np.std(run[k]) * rng.normal(size=run[k].size)
        for k in ("motor_current", "generator_current")
    }
    return Recording("clean", run.fs, ch, None)


@pytest.mark.parametrize(
    ("defect", "duration", "fit_s"),
    [
        # fit runs of 14 s on a 40 s record: their ±40-bin floors (±2.9 Hz) reach the planet's
        # neighbouring comb lines (1.39 Hz apart), the record's (±1.0 Hz) do not (measured: 9.9 %
        # deep before the sizing guard, −0.02 % with it)
        (Spall(gear="planet", planet=2, tooth=3, depth=25e-6), 40.0, 14.0),
        # a 30 µm ring spall, 8× the fit's first depth: the power is not ∝ depth² (measured with
        # one step: 2.4 % shallow; with the second step: −0.01 %)
        (Spall(gear="ring", tooth=3, depth=30e-6), 30.0, None),
    ],
)
def test_fit_finds_the_true_depth_of_a_noise_free_record(paper, defect, duration, fit_s):
    run = simulate(paper.with_defects(defect), duration, 5000.0)
    res = diagnose(clean(run), paper, settings=DiagnosisSettings(severity_duration=fit_s))
    assert res.location == defect.gear
    assert res.severity == pytest.approx(defect.depth, rel=0.005)
    lo, hi = res.severity_interval
    assert lo <= defect.depth <= hi
