"""A speed-controlled rig following a set-point profile (``controller.set_point_file``).

The tracking is checked against the PI loop's own linear theory, derived here from the
configuration alone: the drive train turning rigidly (inertia J reduced to the input member from
the null vector of the stiffness matrix, viscous load B = B_in + (K_bg²/(R_g + R_L) + B_out)/i²),
the armature ``(L·s + R)·i = V − k·ω``, ``(J·s + B)·ω = k·i`` and the PI ``V = (K_p + K_i/s)·e``.
For the ``paper`` rig its closed loop has a dominant pole near −2.5 rad/s (a bandwidth of about
0.4 Hz, the generator's 31.7 N·m·s/rad at the sun dominating B), so a ±8 % profile at 0.1 Hz is
followed with a fifth of its amplitude as error: the test asserts that error, as predicted, rather
than a tolerance picked by hand. The preset's sinusoidal mesh stiffness adds a speed ripple of about
±0.5 % at the mesh frequency (47 Hz), far above the loop's band: the slow speed is compared after a
zero-phase 2 Hz low-pass.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import signal

from epicycle import ConfigError, DataError, ModelInputs, load_config, load_preset, simulate
from epicycle.cli.app import main
from epicycle.config import config_from_toml
from epicycle.dynamics.model import build_model, linear_matrices
from epicycle.gears.geometry import derive_geometry
from epicycle.io import read_model_inputs

W0 = 19.94  # the paper preset's set point, rad/s of the sun
FS = 1000.0


def loop(cfg):
    """Closed-loop transfer function ω_in/ω_ref and the velocity constant K_v = K_i·P(0) of the
    PI loop around the rigid drive train."""
    M, K, _ = linear_matrices(cfg)
    g = derive_geometry(cfg.gear_set)
    _, v = np.linalg.eigh(K)
    mode = v[:, 0] / v[1, 0] * g.r_bs  # rigid rotation with θ_s = 1 (u_s = r_bs·θ_s)
    inertia = mode @ M @ mode
    mot, gen, ctl = cfg.motor, cfg.generator, cfg.controller
    c_gen = gen.back_emf_constant**2 / (gen.armature_resistance + gen.load_resistance)
    b = mot.friction + (c_gen + gen.friction) / g.ratio**2
    k, r, ind = mot.torque_constant, mot.resistance, mot.inductance
    plant_den = np.polyadd(np.polymul([ind, r], [inertia, b]), [k * k])
    num = np.polymul([ctl.kp, ctl.ki], [k])
    den = np.polyadd(np.polymul([1.0, 0.0], plant_den), num)
    return signal.TransferFunction(num, den), ctl.ki * k / (r * b + k * k)


def paper(**sets):
    return load_preset("paper", {"solver.initial_state": "operating_point", **sets})


def slow(x):
    """The speed without the mesh ripple: zero-phase 2 Hz low-pass (gain 1 − 1e-9 at 0.1 Hz)."""
    return signal.sosfiltfilt(signal.butter(4, 2.0, fs=FS, output="sos"), x)


def test_loop_model_is_what_the_docstring_says():
    tf, _ = loop(paper())
    assert max(np.roots(tf.den).real) == pytest.approx(-2.5, abs=0.1)


def test_sinusoidal_profile_is_followed_as_the_pi_loop_predicts(tmp_path):
    f, amp = 0.1, 0.08 * W0
    t = np.arange(0.0, 30.0, 0.01)
    path = tmp_path / "profile.csv"
    np.savetxt(
        path,
        np.column_stack([t, W0 + amp * np.sin(2 * np.pi * f * t)]),
        delimiter=",",
        header="time,set_point",
        comments="",
    )
    cfg = paper(**{"controller.set_point": 0.0, "controller.set_point_file": str(path)})
    res = simulate(cfg, 25.0, FS)
    # the slowest pole (2.5 /s) has decayed by e^-12 at 5 s; the last second is the filter's edge
    window = (res.time >= 5.0) & (res.time <= 24.0)
    tt, w = res.time[window], slow(res["sun_speed"])[window]
    basis = np.column_stack([np.ones_like(tt), np.sin(2 * np.pi * f * tt), np.cos(2 * np.pi * f * tt)])
    (mean, a_sin, a_cos), *_ = np.linalg.lstsq(basis, w, rcond=None)
    tf, _ = loop(cfg)
    _, (h,) = signal.freqresp(tf, [2 * np.pi * f])
    assert mean == pytest.approx(W0, rel=1e-4)
    assert math.hypot(a_sin, a_cos) / amp == pytest.approx(abs(h), rel=0.01)
    assert math.atan2(a_cos, a_sin) == pytest.approx(np.angle(h), abs=math.radians(0.5))
    # the tracking error is the loop's |1 − T| of the profile, far from following it exactly
    error = np.interp(tt, t, W0 + amp * np.sin(2 * np.pi * f * t)) - w
    predicted = abs(1 - h) * amp
    assert 0.15 * amp < predicted < 0.25 * amp
    assert np.abs(error).max() == pytest.approx(predicted, rel=0.01)
    # the carrier turns with the sun through the gear, and the energy ledger still closes
    ratio = derive_geometry(cfg.gear_set).ratio
    assert slow(res["carrier_speed"])[window] * ratio == pytest.approx(w, rel=1e-4)
    assert abs(res.energy.relative_residual) < 1e-4


def test_ramp_lags_by_slope_over_velocity_constant_then_holds():
    # a type-1 loop follows a ramp with the constant lag slope/K_v; after the table the last
    # value is held, and the speed settles on it
    slope = 0.08 * W0 / 10.0
    t = np.array([0.0, 1.0, 11.0])
    series = (t, np.array([W0, W0, 1.08 * W0]))
    res = simulate(paper(), 18.0, FS, inputs=ModelInputs(set_point_series=series))
    _, k_v = loop(paper())
    ramp = (res.time >= 6.0) & (res.time <= 11.0)
    lag = np.interp(res.time[ramp], *series) - slow(res["sun_speed"])[ramp]
    assert lag.mean() == pytest.approx(slope / k_v, rel=0.02)
    assert np.ptp(lag) < 0.05 * lag.mean()
    held = (res.time >= 16.0) & (res.time <= 17.0)  # 2 s after the table's end (e^-12 once more)
    assert slow(res["sun_speed"])[held] == pytest.approx(1.08 * W0, rel=1e-5)
    assert abs(res.energy.relative_residual) < 1e-4


def test_operating_point_starts_at_the_first_set_point():
    # the in-memory series replaces the preset's set point (19.94): the run starts in steady
    # state at the series' first value, and a constant series is the constant set point
    series = (np.array([0.0, 1.0]), np.array([18.0, 18.0]))
    res = simulate(paper(), 0.5, FS, inputs=ModelInputs(set_point_series=series))
    assert res["sun_speed"][0] == pytest.approx(18.0, rel=1e-12)
    assert np.mean(res["sun_speed"]) == pytest.approx(18.0, rel=1e-4)
    constant = simulate(paper(**{"controller.set_point": 18.0}), 0.5, FS)
    assert res["sun_speed"] == pytest.approx(constant["sun_speed"], rel=1e-6)
    assert np.ptp(res["sun_speed"]) > 1e-3 * 18.0  # the mesh ripple: a real run, not a flat line


def test_a_model_without_series_is_unchanged_by_the_feature():
    cfg = paper()
    assert np.array_equal(build_model(cfg).params, build_model(cfg, ModelInputs()).params)
    m = build_model(cfg, ModelInputs(set_point_series=(np.array([0.0, 1.0]), np.array([18.0, 20.0]))))
    assert m.params.size == build_model(cfg).params.size + 4
    assert m.parameter("n_series") == 2
    assert m.parameter("motor_kind") == build_model(cfg).parameter("motor_kind")


def test_diagnosis_step_response_is_the_pi_loops():
    # the diagnosis predicts the loop's lag from a short step run of the model (profile.py); its
    # step response is the rigid drive train's PI loop above, to the mesh compliance's difference
    from epicycle.diagnosis.profile import PROFILE_RATE_HZ, loop_step_response, step_window

    step = loop_step_response(paper(), FS, 20.0)  # 20 Hz smoothing: far above the 0.4 Hz loop
    tau = np.arange(step.size) / PROFILE_RATE_HZ - step_window()[0]
    _, theory = signal.step(loop(paper())[0], T=tau[tau >= 0])
    after = tau[tau >= 0] >= 0.1  # the zero-phase smoothing answers within 0.05 s of the step
    assert np.abs(step[tau >= 0] - theory)[after].max() < 0.005  # the mesh ripple: ±0.001 left
    assert np.abs(step[tau <= -0.1]).max() < 0.005
    assert step[-1] == pytest.approx(1.0, abs=2e-3)  # a type-1 loop: no steady error


def swing(duration: float):
    t = np.arange(0.0, duration + 5.0, 0.05)
    return t, W0 * (1 + 0.08 * np.sin(2 * np.pi * 0.1 * t))


def test_predicted_speed_is_what_a_run_along_the_profile_follows():
    # the set point's correction rests on the speed predicted by convolution with the step
    # response, at the diagnosis's own tracking bandwidth (0.42 Hz on this rig): on a ±8 % swing
    # at 0.1 Hz it is the speed a full run follows, to 8 % of the lag (measured 5.9 %; 9.6 % with
    # the smoothing's whole early answer kept, 3.1 s)
    from epicycle.diagnosis.angle import tracking_hz
    from epicycle.diagnosis.profile import (
        PROFILE_RATE_HZ,
        followed_speed,
        loop_step_response,
        set_point_series,
        step_window,
    )

    track = tracking_hz(paper(), W0 / (2 * np.pi * derive_geometry(paper().gear_set).ratio))
    assert 0.3 < track < 0.5
    t, w = swing(30.0)
    res = simulate(paper(), 30.0, FS, inputs=ModelInputs(set_point_series=(t, w)))
    ts, run = set_point_series(paper(), res["carrier_angle"], FS, track)
    at = (ts >= 4.0) & (ts <= 26.0)  # away from the smoothing's edges
    lead = round(step_window()[0] * PROFILE_RATE_HZ)
    predicted = followed_speed(w, loop_step_response(paper(), FS, track), lead)[: ts.size][at]
    lag = w[: ts.size][at] - run[at]
    assert np.abs(lag).max() > 0.01 * W0  # a real lag, a fifth of the swing
    assert np.abs(predicted - run[at]).max() < 0.08 * np.abs(lag).max()


def test_a_record_shorter_than_the_step_run_gets_the_full_run(monkeypatch):
    # the step run replaces a full run only where it is the shorter; both correct the same lag
    import epicycle.diagnosis.profile as profile
    from epicycle.io import Recording

    t, w = swing(8.0)  # the step run is 9 s
    res = simulate(paper(), 8.0, FS, inputs=ModelInputs(set_point_series=(t, w)))
    rec = Recording("r", FS, {"motor_current": res["motor_current"]}, res["carrier_angle"])
    steps = []
    monkeypatch.setattr(profile, "loop_step_response", lambda *a: steps.append(a) or pytest.fail("step run"))
    drive, _ = profile.profile_drive(paper(), rec, rec.carrier_angle, 0.42, 500.0, ["motor_current"])
    assert not steps and drive.duration == pytest.approx(8.0, abs=1e-3)
    series = drive.inputs.set_point_series
    # the corrected set point leads the measured speed: the loop's lag is added back
    measured = profile.set_point_series(paper(), rec.carrier_angle, FS, 0.42)[1]
    assert np.abs(series[1] - measured).max() > 0.005 * W0


# ------------------------------------------------------------------------------ configuration
def test_file_resolves_against_the_config_folder_and_round_trips(tmp_path, capsys):
    folder = tmp_path / "rig"
    folder.mkdir()
    (folder / "speed.csv").write_text("time,set_point\n0,19\n2,21\n", "utf-8")
    source = folder / "rig.toml"
    source.write_text('extends = "paper"\n[controller]\nset_point = 0.0\nset_point_file = "speed.csv"\n')
    cfg = load_config(source)
    assert cfg.controller.set_point_file == str((folder / "speed.csv").resolve())
    assert main(["config", "show", str(source)]) == 0
    shown = capsys.readouterr().out
    assert 'set_point_file = "' in shown
    assert config_from_toml(shown) == cfg
    t, w = read_model_inputs(cfg).set_point_series
    assert t.tolist() == [0.0, 2.0] and w.tolist() == [19.0, 21.0]
    assert cfg.nominal_input_speed is None  # not known without reading the file
    assert build_model(cfg, read_model_inputs(cfg)).mesh_frequency_nominal == pytest.approx(
        87 * 21.0 / (1 + 87 / 18) / (2 * math.pi)
    )


@pytest.mark.parametrize(
    ("sets", "message"),
    [
        ({"controller.set_point_file": "x.csv"}, "either controller.set_point or controller.set_point_file"),
        (
            {"controller.set_point": 0.0, "controller.set_point_file": "x.csv", "controller.enabled": False},
            "set_point_file needs controller.enabled = true",
        ),
    ],
)
def test_config_errors(sets, message):
    with pytest.raises(ConfigError, match=message):
        load_preset("paper", sets)


@pytest.mark.parametrize(
    ("content", "message"),
    [
        ("time,speed\n0,1\n1,2\n", "missing column 'set_point'"),
        ("time,set_point\n0,19\n1,abc\n", "column 'set_point', row 2"),
        ("time,set_point\n0,19\n1,20\n1,21\n", "column 'time', row 3: time must increase strictly"),
        ("time,set_point\n0,19\n1,0\n", "column 'set_point', row 2: must be > 0"),
        ("time,set_point\n0,19\n", "at least 2 rows"),
        (None, "file not found"),
    ],
)
def test_bad_set_point_file(tmp_path, content, message):
    path = tmp_path / "sp.csv"
    if content is not None:
        path.write_text(content, "utf-8")
    cfg = load_preset("paper", {"controller.set_point": 0.0, "controller.set_point_file": str(path)})
    with pytest.raises(DataError, match=message) as err:
        simulate(cfg, 0.01, 1000)
    assert str(path) in str(err.value)


def test_in_memory_series_is_checked_and_needs_a_controller():
    with pytest.raises(DataError, match=r"inputs.set_point_series: column 'time', row 2"):
        ModelInputs(set_point_series=([0.0, 0.0], [19.0, 20.0]))
    with pytest.raises(DataError, match=r"inputs.set_point_series: column 'set_point', row 1: not a finite"):
        ModelInputs(set_point_series=([0.0, 1.0], [math.nan, 20.0]))
    good = ModelInputs(set_point_series=([0.0, 1.0], [19.0, 20.0]))
    with pytest.raises(ConfigError, match="set-point series needs controller.enabled"):
        simulate(load_preset("nrel-5mw"), 0.01, 1000, inputs=good)
    with pytest.raises(ConfigError, match="torque series needs motor.kind = 'torque'"):
        build_model(paper(), ModelInputs(torque_series=([0.0, 1.0], [1.0, 1.0])))
    cfg = load_preset("paper", {"controller.set_point": 0.0, "controller.set_point_file": "x.csv"})
    with pytest.raises(ConfigError, match="set_point_file = 'x.csv' has not been read"):
        build_model(cfg)


def test_severity_model_at_the_record_speed_drops_the_profile(tmp_path):
    # the diagnosis fits a constant-speed model: the profile's file must not clash with the set point
    from epicycle.diagnosis.severity import config_at_speed

    cfg = load_preset("paper", {"controller.set_point": 0.0, "controller.set_point_file": "x.csv"})
    at = config_at_speed(cfg, 0.5)
    assert at.controller.set_point_file is None
    assert at.controller.set_point == pytest.approx(2 * math.pi * 0.5 * (1 + 87 / 18))


def test_cli_names_the_bad_cell_in_one_line(tmp_path, capsys):
    (tmp_path / "speed.csv").write_text("time,set_point\n0,19\n1,20\n0.5,21\n", "utf-8")
    source = tmp_path / "rig.toml"
    source.write_text('extends = "paper"\n[controller]\nset_point = 0.0\nset_point_file = "speed.csv"\n')
    assert main(["simulate", str(source), "--duration", "0.01", "--fs", "1000"]) == 2
    lines = [ln for ln in capsys.readouterr().err.splitlines() if ln.startswith("error:")]
    assert lines == [
        f"error: {tmp_path.resolve() / 'speed.csv'}: column 'time', row 3: time must increase strictly"
    ]
