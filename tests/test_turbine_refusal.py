"""The refusal's speed band for a wind turbine (issue 13 with issue 11's refusal,
diagnosis/applicability.py): a turbine runs between its controller's minimum and rated speed, not
within ±25 % of one nominal point. A region-2 record (6 and 8 m/s, turbulent) of
``nrel-5mw-turbine`` with the PMSG turns 26–45 % below rated and is accepted by the
``nrel-5mw-pmsg`` model (which names ROSCO's NREL 5 MW controller); records at half the
controller's minimum speed or 1.5 × its rated speed are refused with one line naming the band and
its source. The DC rigs keep ±25 % of their nominal speed (tests/test_diagnosis_refusal.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from bad_input import refused

from epicycle import load_preset, simulate
from epicycle.diagnosis import DiagnosisSettings, diagnose, estimate_carrier_hz
from epicycle.diagnosis.applicability import misfits, speed_band, speed_misfit
from epicycle.diagnosis.stator import (
    STATOR_PHASES,
    electrical_turns_per_carrier_turn,
    phase_current_noise,
    stator_record,
)
from epicycle.diagnosis.stator_profile import at_record_load, stator_torque
from epicycle.io import Recording, read_turbine

PMSG_ON_TURBINE = {"generator.enabled": True, "generator.kind": "pmsg", "drivetrain.ideal_generator": False}


@pytest.fixture(scope="module")
def pmsg():
    return load_preset("nrel-5mw-pmsg")


@pytest.fixture(scope="module")
def discon():
    return read_turbine()  # ROSCO's NREL 5 MW files: DISCON.IN and the ElastoDyn deck


def test_the_band_is_the_controllers_minimum_to_rated_speed(pmsg, discon):
    """Against the files themselves: VS_MinOMSpd and VS_RefSpd of DISCON.IN over ElastoDyn's
    GBRatio (97, which the configuration's stage and gear ratios make), ±10 %; the turbine preset
    reads its own controller, the PMSG preset the one it names; the DC rig keeps ±25 %."""
    lo = discon.discon["VS_MinOMSpd"] / discon.gearbox_ratio / (2 * math.pi)
    hi = discon.discon["VS_RefSpd"] / discon.gearbox_ratio / (2 * math.pi)
    for cfg in (pmsg, load_preset("nrel-5mw-turbine")):
        band = speed_band(cfg)
        assert band.low_hz == pytest.approx(0.9 * lo, rel=1e-9)
        assert band.high_hz == pytest.approx(1.1 * hi, rel=1e-9)
        assert "VS_MinOMSpd" in band.source and "DISCON.IN" in band.source
    nrel = load_preset("nrel-5mw")  # the DC-generator equivalent of the same stage: as before
    nominal = nrel.model.nominal_input_speed / (2 * math.pi)
    assert (speed_band(nrel).low_hz, speed_band(nrel).high_hz) == pytest.approx(
        (0.75 * nominal, 1.25 * nominal)
    )


@pytest.mark.parametrize("wind", [6.0, 8.0])
def test_region_2_turbine_records_are_accepted(pmsg, wind):
    """2 s of the turbine with the PMSG in turbulent wind (TI 0.1), 90 dB on each phase: the
    carrier turns 26 % (8 m/s) and 45 % (6 m/s) below rated — refused by the ±25 % band — and the
    refusal finds nothing that does not fit (speed, sample rate, mesh line, current level)."""
    over = PMSG_ON_TURBINE | {"wind.mean_speed": wind, "wind.turbulence_intensity": 0.1}
    run = simulate(load_preset("nrel-5mw-turbine", over), 2.0, 1000.0)
    phases = phase_current_noise({k: run[k] for k in STATOR_PHASES}, 90.0, np.random.default_rng(3))
    rec = Recording("turbine", run.fs, phases)
    config = at_record_load(pmsg, stator_torque(rec, pmsg))
    stator = stator_record(rec, config)
    carrier_hz, source = estimate_carrier_hz(stator, config)
    assert carrier_hz == pytest.approx(run["carrier_speed"].mean() / (2 * math.pi), rel=2e-3)
    rated = pmsg.model.nominal_input_speed / (2 * math.pi)
    assert carrier_hz < 0.75 * rated  # outside the DC rigs' band
    assert misfits(stator, config, DiagnosisSettings(), carrier_hz, source) == []


def three_phase(config, carrier_rad_s: float, fs: float = 500.0, duration: float = 12.0) -> Recording:
    t = np.arange(int(fs * duration)) / fs
    theta = electrical_turns_per_carrier_turn(config) * carrier_rad_s * t
    return Recording(
        "rec", fs, {k: 1000.0 * np.cos(theta - i * 2 * np.pi / 3) for i, k in enumerate(STATOR_PHASES)}
    )


@pytest.mark.parametrize("share", [0.5, 1.5])
def test_records_off_the_controllers_speeds_are_refused(pmsg, discon, share):
    """Phase currents whose electrical frequency puts the carrier at half the controller's
    minimum speed (below cut-in: the turbine does not generate) or at 1.5 × rated (another,
    faster machine): not applicable, one reason naming the band and where it comes from."""
    w_min, w_rated = (discon.discon[k] / discon.gearbox_ratio for k in ("VS_MinOMSpd", "VS_RefSpd"))
    res = diagnose(three_phase(pmsg, share * (w_min if share < 1 else w_rated)), pmsg)
    assert res.status == "not applicable" and not res.detected
    reason = res.not_applicable_reason
    band = speed_band(pmsg)
    assert f"{band.low_hz:.4g}–{band.high_hz:.4g} Hz" in reason
    assert "VS_MinOMSpd" in reason and "DISCON.IN" in reason and "\n" not in reason


def test_the_turbine_configuration_reads_its_own_controller(discon):
    """nrel-5mw-turbine (a [rotor]): its band from its turbine_controller's DISCON.IN; 8 m/s's
    steady speed (0.952 rad/s, 25 % under rated) fits, half the minimum does not."""
    turbine = load_preset("nrel-5mw-turbine")
    assert speed_misfit(turbine, 0.9524 / (2 * math.pi), "test") is None
    half = 0.5 * discon.discon["VS_MinOMSpd"] / discon.gearbox_ratio / (2 * math.pi)
    assert "turbine controller" in speed_misfit(turbine, half, "test")


def test_cli_refuses_a_record_below_the_controllers_minimum_in_one_line(tmp_path, capsys, pmsg, discon):
    rec = three_phase(pmsg, 0.5 * discon.discon["VS_MinOMSpd"] / discon.gearbox_ratio)
    t = np.arange(rec.channels[STATOR_PHASES[0]].size) / rec.fs
    columns = np.column_stack([t] + [rec.channels[k] for k in STATOR_PHASES])
    np.savetxt(
        tmp_path / "rec.csv", columns, delimiter=",", header="time," + ",".join(STATOR_PHASES), comments=""
    )
    line = refused(capsys, tmp_path, ["diagnose", "rec.csv", "--preset", "nrel-5mw-pmsg"], "rec.csv")
    assert "VS_MinOMSpd" in line and "plausible" in line and "nrel-5mw-pmsg" in line
