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


def preset(name: str):
    return load_preset(name, {"solver.initial_state": "operating_point"})


def clean(run) -> Recording:
    """The record's two currents with noise 80 dB below their ripple: the detection needs a floor."""
    rng = np.random.default_rng(0)
    ch = {
        k: run[k] + 1e-4 * np.std(run[k]) * rng.normal(size=run[k].size)
        for k in ("motor_current", "generator_current")
        if k in run.channels
    }
    return Recording("clean", run.fs, ch, None)


@pytest.mark.parametrize(
    ("name", "defect", "duration", "fit_s"),
    [
        # fit runs of 14 s on a 40 s record: their ±40-bin floors (±2.9 Hz) reach the planet's
        # neighbouring comb lines (1.39 Hz apart), the record's (±1.0 Hz) do not (measured: 9.9 %
        # deep before the sizing guard, −0.02 % with it)
        ("paper", Spall(gear="planet", planet=2, tooth=3, depth=25e-6), 40.0, 14.0),
        # a 30 µm ring spall, 8× the fit's first depth: the power is not ∝ depth² (measured with
        # one step: 2.4 % shallow; with the second step: −0.01 %)
        ("paper", Spall(gear="ring", tooth=3, depth=30e-6), 30.0, None),
        # a sequentially phased ring (lines at multiples of 3 carrier orders): a guard of every
        # l·f_m ± k·f_d left no floor bins (measured: this record 2.5 % shallow; 33 and 55 µm
        # spalls of bench_diagnosis.py at 20 dB sized 2.5 and 1.2 µm)
        ("nrel-5mw", Spall(gear="ring", tooth=3, depth=40e-6), 30.0, None),
    ],
)
def test_fit_finds_the_true_depth_of_a_noise_free_record(name, defect, duration, fit_s):
    config = preset(name)
    run = simulate(config.with_defects(defect), duration, 5000.0)
    res = diagnose(clean(run), config, settings=DiagnosisSettings(severity_duration=fit_s))
    assert res.location == defect.gear
    assert res.severity == pytest.approx(defect.depth, rel=0.005)
    lo, hi = res.severity_interval
    assert lo <= defect.depth <= hi


@pytest.mark.parametrize("revolutions", [16 / 3, 40 / 3])
def test_sizing_floors_keep_a_floor_where_the_comb_guard_leaves_none(revolutions):
    """An in-phase nrel-5mw ring (19/17/56: its family continued at the defect frequency covers
    every bin of a short run, measured 100 % guarded at 5.3 revolutions): the floors there fall
    back to the detection's, not to the spectrum's mean (which is the mesh lines' and read the
    lines' excess as 0). A white floor of 1 per order, mesh lines of 1e4, ring lines of 10 each:
    the excess is 10 per line."""
    from epicycle.diagnosis.analysis import LineAnalysis
    from epicycle.diagnosis.lines import line_bins, line_families
    from epicycle.diagnosis.uncertainty import sized_excess, sizing_guard
    from epicycle.gears.kinematics import fault_frequencies

    settings = DiagnosisSettings()
    cfg = load_preset("nrel-5mw", {"mesh.phasing": "in_phase"})
    gs = cfg.gear_set
    ff = fault_frequencies(gs.sun_teeth, gs.planet_teeth, gs.ring_teeth, gs.n_planets, 1.0)
    rate = 4 * (settings.mesh_harmonics + 0.6) * ff["mesh"]
    n = round(rate * revolutions)
    res = rate / n
    families, _ = line_families(cfg, 1.0, rate, res, settings)
    f = np.arange(n // 2 + 1) * res
    p = np.ones(f.size)
    for h in (1, 2, 3):
        p[line_bins(f, np.array([h * ff["mesh"]]))] += 1e4 / res
    lines = families["ring"]
    p[line_bins(f, lines)] += 10.0 / res
    a = LineAnalysis({}, {}, {}, None, {}, {}, {"i": (f, p)}, families, 1.0, "given", ff, rate, n)
    if revolutions < 6:
        assert sizing_guard(a, "ring").mean() > 0.95
    np.testing.assert_allclose(sized_excess(a, "ring"), 10.0, rtol=0.02)
