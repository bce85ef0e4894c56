"""The turbine itself as the diagnosis model of stator-current records (issue 13;
diagnosis/stator_turbine.py): the operating point read back from a turbine record, the choice of
the lines a size is fitted on, and a turbine record's size from the turbine model. The 60 s
turbulent records (8 and 16 m/s, 20 dB) are in benchmarks/bench_stator.py --model turbine."""

from __future__ import annotations

import math

import numpy as np
import pytest

from epicycle import load_preset, simulate
from epicycle.config import Spall
from epicycle.diagnosis import DiagnosisSettings, diagnose
from epicycle.diagnosis.stator import STATOR_PHASES, phase_current_noise, stator_record
from epicycle.diagnosis.stator_profile import severity_withheld, stator_torque
from epicycle.diagnosis.stator_turbine import kept_lines, mean_carrier_speed, turbine_at_record
from epicycle.io import Recording

SPALL = Spall(gear="sun", tooth=5, depth=20e-6)


@pytest.fixture(scope="module")
def turbine():
    return load_preset("nrel-5mw-turbine-pmsg")


def test_the_preset_is_the_turbine_with_the_pmsg_overrides(turbine):
    over = {"generator.enabled": True, "generator.kind": "pmsg", "drivetrain.ideal_generator": False}
    same = load_preset("nrel-5mw-turbine", over).model_dump()
    assert {k: v for k, v in turbine.model_dump().items() if k != "name" and k != "description"} == {
        k: v for k, v in same.items() if k != "name" and k != "description"
    }


def test_operating_point_read_back_from_a_steady_rosco_record(turbine):
    """3 s of the turbine under ROSCO in a steady 9 m/s wind (region 2): the steady wind whose
    operating point holds the record's mean carrier speed and stator torque (from the phase
    currents alone) is 9 m/s, and its held demands are the record's."""
    res = simulate(turbine.with_overrides({"wind.mean_speed": 9.0}), 3.0, 500.0)
    phases = Recording("r", res.fs, {k: res[k] for k in STATOR_PHASES})
    speed = mean_carrier_speed(stator_record(phases, turbine))
    torque = stator_torque(phases, turbine)
    assert speed == pytest.approx(np.mean(res["carrier_speed"]), rel=1e-4)
    at = turbine_at_record(turbine, speed, torque)
    assert at.wind.mean_speed == pytest.approx(9.0, rel=2e-3)
    assert at.turbine_controller.kind == "fixed" and at.wind.turbulence_intensity == 0.0
    assert at.turbine_controller.generator_torque == pytest.approx(np.mean(res["generator_torque"]), rel=1e-3)
    assert at.turbine_controller.pitch_deg == 0.0


def test_region_3_keeps_rated_speed_and_a_wind_above_rated(turbine):
    rated = turbine_at_record(turbine.with_overrides({"wind.mean_speed": 20.0}), 1.2665, 43093.5)
    assert rated.wind.mean_speed == 20.0 and rated.turbine_controller.pitch_deg > 10.0
    below = turbine_at_record(turbine, 1.2665, 43093.5)  # the configuration's 8 m/s is below rated
    assert below.wind.mean_speed == 16.0 and below.turbine_controller.pitch_deg > 5.0


def test_a_line_the_record_buries_is_left_out_of_the_fit():
    """Model lines ∝ 1/k² at depth d₁; the record holds them at 3× d₁ (9× the power) except the
    first, buried under a floor 100× the model's line there (the record shows no excess on it):
    the fit keeps the others and gives 3·d₁; with that floor low, the first line is kept too."""
    k = np.arange(1.0, 9.0)
    model = 1.0 / k**2
    floor = np.full(k.size, 1e-3)
    measured = 9.0 * model
    measured[0], floor[0] = 0.0, 100.0
    keep = kept_lines(model, measured, floor)
    assert keep.tolist() == [False] + [True] * 7
    assert math.sqrt(measured[keep].sum() / model[keep].sum()) == pytest.approx(3.0)
    floor[0] = 1e-3
    measured[0] = 9.0
    assert kept_lines(model, measured, floor).all()


def test_rigid_rotor_model_still_withholds_the_turbine_preset_sizes(turbine):
    assert severity_withheld(load_preset("nrel-5mw-pmsg"), 0.04).startswith("severity withheld")
    assert severity_withheld(turbine, 0.04) == ""


def test_turbine_record_sized_right_with_the_turbine_model(turbine):
    """A 20 µm sun spall in 24 s of the turbine under ROSCO in a steady 16 m/s wind (rated speed,
    pitched), phase noise 100 dB below the phase currents: diagnosed with the turbine model (its
    wind left at 20 m/s, not the record's), the spall is found on the sun and sized within ±35 %
    with a 95 % interval that holds 20 µm. (The stage-and-PMSG model, rotor rigid on the carrier,
    sizes this record 0.46 µm: measured, docs/generator.md.)"""
    record = turbine.with_overrides({"wind.mean_speed": 16.0}).with_defects(SPALL)
    res = simulate(record, 24.0, 1000.0)
    noisy = phase_current_noise({k: res[k] for k in STATOR_PHASES}, 100.0, np.random.default_rng(3))
    model = turbine.with_overrides({"wind.mean_speed": 20.0})
    settings = DiagnosisSettings(realizations=40)  # the model runs' default length (66 s here)
    out = diagnose(Recording("rated", 1000.0, noisy), model, settings=settings)
    assert out.detected and out.location == "sun"
    assert out.severity == pytest.approx(20e-6, rel=0.35)
    low, high = out.severity_interval
    assert low <= 20e-6 <= high
    assert out.severity_note.startswith("severity model: the turbine at the record's operating point")
    assert "steady 20 m/s wind" in out.severity_note  # region 3: the configuration's wind, above rated
