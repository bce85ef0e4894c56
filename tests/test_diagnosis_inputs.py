"""The inputs of a diagnosis: wrapped carrier angles, float32 time columns, channels the model does
not have, the configuration the command needs, and a simulation's ``time`` channel (bugs of issue 11,
each test failing before its fix)."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from epicycle import DataError, load_preset, simulate
from epicycle.cli.app import main
from epicycle.diagnosis import diagnose, estimate_carrier_hz
from epicycle.io import Recording, read_recording

FS = 2000.0


@pytest.fixture(scope="module")
def paper():
    return load_preset("paper", {"solver.initial_state": "operating_point"})


@pytest.fixture(scope="module")
def healthy(paper):
    return simulate(paper, 12.0, FS)


def _error_lines(capsys) -> list[str]:
    return [ln for ln in capsys.readouterr().err.splitlines() if ln.startswith("error:")]


# ---------------------------------------------------------------------------- carrier angle
@pytest.mark.parametrize("wrap", ["0..2pi", "-pi..pi"])
def test_a_wrapped_carrier_angle_is_unwrapped(tmp_path, healthy, paper, wrap):
    """A tacho-derived angle channel is a sawtooth; read as it is, (a[-1] − a[0])/T gave a
    negative or near-zero speed ("nominal_input_speed: Input should be greater than 0")."""
    angle = healthy["carrier_angle"]
    wrapped = np.mod(angle, 2 * np.pi) if wrap == "0..2pi" else np.angle(np.exp(1j * angle))
    path = tmp_path / "rec.parquet"
    pd.DataFrame(
        {"time": healthy.time, "generator_current": healthy["generator_current"], "theta": wrapped}
    ).to_parquet(path)
    rec = read_recording(path, angle_column="theta")
    offset = rec.carrier_angle[0] - angle[0]
    assert offset == pytest.approx(2 * np.pi * round(offset / (2 * np.pi)), abs=1e-9)
    np.testing.assert_allclose(rec.carrier_angle - offset, angle, atol=1e-9)
    f_c, source = estimate_carrier_hz(rec, paper)
    true = float(np.mean(healthy["carrier_speed"])) / (2 * np.pi)
    assert source == "carrier angle" and f_c == pytest.approx(true, rel=1e-4)


def test_an_angle_that_turns_backwards_or_jumps_back_is_refused(tmp_path, healthy):
    angle = healthy["carrier_angle"]
    frame = pd.DataFrame({"time": healthy.time, "generator_current": healthy["generator_current"]})
    backwards = tmp_path / "backwards.parquet"
    frame.assign(theta=np.mod(-angle, 2 * np.pi)).to_parquet(backwards)  # wrapped, turning backwards
    with pytest.raises(DataError, match=r"channel 'theta'.*decreases.*backwards"):
        read_recording(backwards, angle_column="theta")
    glitch = angle.copy()
    glitch[5000:] -= 0.5  # a step back of 0.5 rad at row 5001 (not a wrap)
    bad = tmp_path / "glitch.parquet"
    frame.assign(theta=glitch).to_parquet(bad)
    with pytest.raises(DataError, match=r"channel 'theta', row 5001: .*decreases"):
        read_recording(bad, angle_column="theta")


def test_the_carrier_frequency_is_a_least_squares_slope_of_the_angle(paper):
    """An angle with encoder noise: the end points alone are off by ~1 % (σ √2 / (2π T)); the
    least-squares slope by ~0.03 %."""
    rng = np.random.default_rng(5)
    n, f_c = 20000, 0.55
    t = np.arange(n) / FS
    angle = 2 * np.pi * f_c * t + rng.normal(scale=0.5, size=n)
    angle[0], angle[-1] = angle[0] - 1.0, angle[-1] + 1.0  # and a glitch at each end
    rec = Recording("noisy angle", FS, {"generator_current": np.sin(t)}, angle)
    assert estimate_carrier_hz(rec, paper)[0] == pytest.approx(f_c, rel=1e-3)


# ---------------------------------------------------------------------------- float32 time
@pytest.mark.parametrize("fs", [2000.0, 10000.0])
@pytest.mark.parametrize("kind", ["parquet", "csv"])
def test_a_float32_time_column_is_uniform_sampling(tmp_path, kind, fs):
    """float32 time rounds to 3.8 µs at 60 s: steps of 100 µs then vary by 4 % (the tolerance was
    0.1 % of the step), and the median step is off by up to a rounding step."""
    n = int(60 * fs)
    t = (np.arange(n) / fs).astype(np.float32)
    x = np.sin(2 * np.pi * 47.3 * np.arange(n) / fs)
    frame = pd.DataFrame({"time": t, "motor_current": x})
    path = tmp_path / f"rec.{kind}"
    if kind == "parquet":
        frame.to_parquet(path)
    else:
        frame.to_csv(path, index=False, float_format="%.9g")  # float32's 9 digits (as numpy's savetxt)
    rec = read_recording(path)
    assert rec.fs == pytest.approx(fs, rel=1e-6)


def test_float32_time_still_refuses_a_gap(tmp_path):
    t = (np.arange(120000) / 2000.0).astype(np.float32)
    t[60000:] += np.float32(0.01)  # 20 samples missing
    path = tmp_path / "gap.parquet"
    pd.DataFrame({"time": t, "motor_current": np.ones(t.size)}).to_parquet(path)
    with pytest.raises(DataError, match="row 60001: non-uniform sampling"):
        read_recording(path)


def test_float64_time_far_from_zero(tmp_path):
    """A time stamp of 1.7e9 s (Unix time) resolves 0.24 µs: 0.24 % of a 100 µs step."""
    t = 1.7e9 + np.arange(20000) / 10000.0
    path = tmp_path / "unix.parquet"
    pd.DataFrame({"time": t, "motor_current": np.ones(t.size)}).to_parquet(path)
    assert read_recording(path).fs == pytest.approx(10000.0, rel=1e-6)


# ---------------------------------------------------------------------------- channels
def test_a_channel_the_model_does_not_have_is_a_data_error(tmp_path, capsys, healthy, paper):
    """``--channels a1`` on a file that has an ``a1`` column ended in ``KeyError: "no channel
    'a1'"`` (the healthy model was asked for it)."""
    path = tmp_path / "rec.csv"
    pd.DataFrame({"time": healthy.time, "a1": healthy["generator_current"]}).to_csv(path, index=False)
    with pytest.raises(DataError, match=r"rec.csv: channel 'a1' is not a current of the model"):
        diagnose(read_recording(path, channels=["a1"]), paper)
    code = main(["diagnose", str(path), "--preset", "paper", "--channels", "a1"])
    err = _error_lines(capsys)
    assert code == 2 and len(err) == 1
    assert str(path) in err[0] and "'a1'" in err[0] and "motor_current, generator_current" in err[0]
    code = main(["diagnose", str(path), "--preset", "paper", "--channels", "[b]"])  # not in the file
    err = _error_lines(capsys)
    assert code == 2 and len(err) == 1 and "missing channel '[b]'" in err[0] and "time, a1" in err[0]


# ---------------------------------------------------------------------------- the configuration
def test_diagnose_needs_a_configuration(tmp_path, capsys, healthy):
    path = tmp_path / "rec.parquet"
    healthy.save(path)
    report = tmp_path / "report.md"
    code = main(["diagnose", str(path), "--out", str(report)])
    err = _error_lines(capsys)
    assert code == 2 and len(err) == 1 and "--config" in err[0] and "--preset" in err[0]
    assert not report.exists()


# ---------------------------------------------------------------------------- time channel
def test_a_simulation_has_the_time_channel_the_readme_lists(tmp_path, healthy):
    assert healthy["time"] is healthy.time
    np.testing.assert_allclose(healthy["time"], np.arange(healthy.time.size) / FS, rtol=0, atol=1e-12)
    path = tmp_path / "run.parquet"
    back = type(healthy).load(healthy.save(path))
    np.testing.assert_array_equal(back["time"], healthy["time"])
    assert math.isclose(back.fs, FS)
