"""How the diagnosis integrates its model: the method chosen per rig (model.model_method) and the
raised tolerance (MODEL_ATOL) agree with a tight reference run on the defect's signal."""

from __future__ import annotations

import numpy as np
import pytest

from epicycle.config import load_preset
from epicycle.diagnosis.model import equivalent_spall, model_config, model_method
from epicycle.dynamics.simulation import simulate


def test_method_is_the_cheaper_one_per_rig():
    # the paper rig's steps are stability-limited (RK23's three evaluations a step win); nrel-5mw's
    # are set by the tolerance at the rectangular wave's tooth-pair changes (RK45's order wins)
    assert model_method(load_preset("paper")) == "RK23"
    assert model_method(load_preset("nrel-5mw")) == "RK45"
    assert model_method(equivalent_spall(load_preset("paper"), "ring", 2e-5)) == "RK23"  # defects left out


def test_method_left_alone_where_not_chosen():
    implicit = load_preset("paper").with_overrides({"solver.method": "Radau"})
    assert model_method(implicit) == "Radau"
    turbine = load_preset("nrel-5mw-turbine")
    assert model_method(turbine) == turbine.solver.method


def _defect_signal(config, location, depth, channel, duration, fs, settle):
    out = []
    for c in (config, equivalent_spall(config, location, depth)):
        x = np.asarray(simulate(c, duration, fs)[channel])
        out.append(x[round(settle * fs) :])
    return out[1] - out[0]


@pytest.mark.parametrize(
    ("preset", "location", "depth", "channel", "duration", "fs", "power_tol"),
    [
        ("paper", "ring", 20e-6, "motor_current", 3.0, 10_000.0, 1e-3),  # measured 2e-7 at 8 s
        ("nrel-5mw", "sun", 0.4e-6, "generator_current", 12.0, 500.0, 1e-2),  # 2.9e-3 at 20 s
        ("dtu-5mw", "sun", 1e-6, "generator_current", 12.0, 711.0, 1e-2),  # RK23 here: 5.8e-4
    ],
)
def test_model_runs_match_a_tight_reference(preset, location, depth, channel, duration, fs, power_tol):
    config = load_preset(preset)
    tight = config.with_overrides({"solver.method": "RK45", "solver.rtol": 1e-9, "solver.atol": 1e-9})
    model = model_config(config.with_overrides({"solver.method": model_method(config)}))
    assert model.solver.atol == pytest.approx(1e-4)
    ref = _defect_signal(tight, location, depth, channel, duration, fs, 1.0)
    got = _defect_signal(model, location, depth, channel, duration, fs, 1.0)
    assert abs(np.sum(got**2) / np.sum(ref**2) - 1) < power_tol
    assert np.sqrt(np.mean((got - ref) ** 2) / np.mean(ref**2)) < 10 * power_tol
