"""The detectability study's speed-variation axis: records whose speed swings within the record,
analysed in the carrier-angle domain, keep the family statistic's detection limit; the same
records read in the time domain lose it."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from epicycle.cli.app import main
from epicycle.config import load_preset
from epicycle.diagnosis import DetectabilityResult, detectability
from epicycle.diagnosis.swing import swing_inputs, swing_profile
from epicycle.errors import ConfigError
from epicycle.results import to_plain

FAMILY = "family statistic"
# sun spalls of 0.2, 0.93, 4.3 and 20 µm in 8 s records at 20 dB: at constant speed the family
# statistic detects 4.3 µm in every draw and 0.93 µm in almost none (limit ≈ 3.6 µm)
SMALL = dict(snrs=(20.0,), n_sizes=4, types=("spall",), locations=("sun",), realizations=20, duration=8.0)


@pytest.fixture(scope="module")
def angle_study():
    return detectability("paper", speed_variations=(0.0, 0.08), domain="angle", **SMALL)


def test_angle_domain_keeps_the_family_limit_under_a_speed_swing(angle_study, tmp_path):
    res = angle_study
    assert list(res.variations) == [0.0, 0.08] and res.drive == "set point" and res.domain == "angle"
    # the rig's speed loop follows the ±8 % set point: the carrier speed swings about as much
    # (7.2–7.9 % measured over seeds 0–2: the loop lags, the speed is followed at 0.42 Hz)
    assert res.speed_swing["0.0"] < 0.002
    assert 0.06 < res.speed_swing["0.08"] < 0.085
    at0, at8 = (res.limits[k]["20.0"] for k in ("sun/spall", "sun/spall@0.08"))
    assert at0[FAMILY] is not None and at8[FAMILY] is not None
    # measured ratio 0.99–1.02 over seeds 0–2: the limit sits between the 2nd and 3rd size in
    # both; 1.5 would need the 4.3 µm spall to be missed in more than 10 % of the draws
    assert at8[FAMILY] / at0[FAMILY] < 1.5, (at0, at8)
    assert res.pd_at_1pct["sun/spall@0.08"]["20.0"][FAMILY][2] >= 0.9
    # ripple and kurtosis read the swing itself (the current's level follows the speed): swamped
    assert at8["ripple std/mean"] is None and at8["kurtosis"] is None
    assert res.limit_vs_variation("sun/spall", 20.0, FAMILY) == [at0[FAMILY], at8[FAMILY]]

    paths = res.write_report(tmp_path)
    assert paths["speed"].read_bytes()[:4] == b"\x89PNG"
    back = DetectabilityResult.load(paths["json"])
    assert to_plain(back.as_dict()) == to_plain(res.as_dict())
    assert back.table_markdown() == res.table_markdown()
    assert "| sun/spall (depth, m) | ±8 % | 20 |" in res.table_markdown()
    assert "carrier speed" in paths["report"].read_text("utf-8")
    assert len(res.plot("speed").axes) == 1
    assert "±8 %" in res.plot("auc", variation=0.08).axes[0].get_title()


def test_time_domain_loses_the_family_statistic_under_the_same_swing(angle_study):
    """Without the resampling to angle the swing smears every family line over tens of bins."""
    res = detectability("paper", speed_variations=(0.08,), domain="time", **SMALL)
    assert res.speed_swing["0.08"] == angle_study.speed_swing["0.08"]  # the same records
    limit = res.limits["sun/spall@0.08"]["20.0"][FAMILY]
    at0 = angle_study.limits["sun/spall"]["20.0"][FAMILY]
    # measured: 17 µm or beyond the grid (seeds 0–2), against 3.6 µm in the angle domain
    assert limit is None or limit > 3 * at0, limit
    assert res.pd_at_1pct["sun/spall@0.08"]["20.0"][FAMILY][2] <= 0.5


def test_old_results_read_as_constant_speed(angle_study):
    data = to_plain(angle_study.as_dict())
    for name in ("speed_variations", "measured_carrier_speed_swing", "swung", "domain"):
        del data[name]
    for name in ("auc", "detection_probability_at_1pct_far", "detection_limit_90pct", "roc"):
        del data[name]["sun/spall@0.08"]
    old = DetectabilityResult.from_dict(data)
    assert list(old.variations) == [0.0] and old.domain == "time"
    assert old.limits["sun/spall"] == angle_study.limits["sun/spall"]
    assert "±0 %" in old.table_markdown()


def test_swing_profile_and_inputs():
    t, f = swing_profile(np.random.default_rng(3), 14.0, 0.2)
    inside = f[t <= 14.0]
    assert inside.min() == pytest.approx(0.8) and inside.max() == pytest.approx(1.2)
    _, g = swing_profile(np.random.default_rng(3), 14.0, 0.02)
    np.testing.assert_allclose(g - 1, (f - 1) / 10)  # one shape, scaled by the variation
    _, h = swing_profile(np.random.default_rng(3), 14.0, 0.2, centred=False)
    assert np.abs(h - 1).max() == pytest.approx(0.2)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        paper, turbine = load_preset("paper"), load_preset("nrel-5mw")
    cfg, inputs = swing_inputs(paper, t, f)
    assert cfg.controller.set_point == 0 and inputs.torque_series is None
    np.testing.assert_allclose(inputs.set_point_series[1], paper.controller.set_point * f)
    cfg, inputs = swing_inputs(turbine, t, f)
    assert cfg.motor.torque == 0 and inputs.set_point_series is None
    np.testing.assert_allclose(inputs.torque_series[1], turbine.motor.torque * f)
    with pytest.raises(ConfigError, match="set_point"):
        swing_inputs(paper.with_overrides({"controller.set_point": 0.0}), t, f)


def test_speed_variation_options_are_checked(capsys):
    assert main(["study", "detectability", "--speed-variation", "8"]) == 2
    assert "--speed-variation" in capsys.readouterr().err
    assert main(["study", "detectability", "--speed-variation", "0,fast"]) == 2
    assert "expected fractions" in capsys.readouterr().err
    assert main(["study", "detectability", "--speed-variation", "0.1", "--domain", "freq"]) == 2
    assert "--domain" in capsys.readouterr().err
