"""The angle domain: order tracking, the tacholess angle, speed channels, diagnosis at varying speed."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from conftest import noisy

from epicycle import DataError, ModelInputs, load_preset, simulate
from epicycle.diagnosis import DiagnosisSettings, analyse, diagnose
from epicycle.diagnosis.angle import angle_frame, carrier_angle
from epicycle.errors import GeometryWarning
from epicycle.io import Recording, read_recording
from epicycle.signal import psd
from epicycle.signal.orders import resample_to_angle, ridge_path, smooth_angle


def chirp(fs: float = 2000.0, duration: float = 20.0, swing: float = 0.2):
    """A shaft at 5 rev/s ± ``swing`` (one slow sine) and its angle."""
    t = np.arange(int(duration * fs)) / fs
    rate = 5.0 * (1 + swing * np.sin(2 * np.pi * t / duration))
    angle = 2 * np.pi * np.cumsum(rate) / fs
    return t, angle


def test_an_order_line_is_sharp_in_the_angle_domain_and_smeared_in_time():
    fs = 2000.0
    _, angle = chirp(fs)
    x = np.cos(30 * angle)  # order 30
    r = resample_to_angle(x, fs, angle, 256, 40)
    orders, p = psd(r.x, r.samples_per_rev)
    lobe = np.abs(orders - 30) <= 2 * (orders[1] - orders[0])
    assert p[lobe].sum() / p.sum() > 0.99  # all the power within ±2 bins of order 30
    f, q = psd(x, fs)
    line = np.abs(f - 150.0) <= 2 * (f[1] - f[0])
    assert q[line].sum() / q.sum() < 0.05  # in time, ±20 % smears it over ±30 Hz


def test_resampling_does_not_alias_what_lies_above_the_band():
    fs = 4000.0
    _, angle = chirp(fs, swing=0.2)
    # order 230 at 4–6 rev/s (920–1380 Hz) would fold onto order 30 at 200 samples per revolution,
    # inside the kept band (orders ≤ 40); the anti-aliasing low-pass must remove it first
    x = np.cos(10 * angle) + np.cos(230 * angle)
    r = resample_to_angle(x, fs, angle, 200, 40)
    orders, p = psd(r.x, r.samples_per_rev)
    d = orders[1] - orders[0]
    alias = p[np.abs(orders - 30) <= 2 * d].sum()
    wanted = p[np.abs(orders - 10) <= 2 * d].sum()
    assert alias < 1e-8 * wanted
    # without the filter (plain interpolation at the grid angles) it is there
    plain = np.interp(r.angle, angle, x)
    orders, p = psd(plain, 200)
    assert p[np.abs(orders - 30) <= 2 * d].sum() > 1e-3 * wanted


def test_resampling_refuses_too_few_samples_per_revolution_for_the_speed_range():
    _, angle = chirp(swing=0.2)
    with pytest.raises(DataError, match="samples per revolution"):
        resample_to_angle(np.zeros(angle.size), 2000.0, angle, 100, 40)


def test_the_grid_is_anchored_to_the_absolute_angle():
    fs = 2000.0
    _, angle = chirp(fs)
    x = np.sin(7 * angle)
    whole = resample_to_angle(x, fs, angle, 128, 20)
    late = resample_to_angle(x[1234:], fs, angle[1234:], 128, 20)
    k = np.searchsorted(whole.angle, late.angle[100])
    assert whole.angle[k] == pytest.approx(late.angle[100], abs=1e-9)
    assert late.x[100:2000] == pytest.approx(whole.x[k : k + 1900], abs=1e-3)


def test_ridge_path_follows_a_line_below_the_frame_maximum_of_the_noise():
    rng = np.random.default_rng(3)
    score = rng.gumbel(size=(60, 200))
    truth = np.round(30 + 12 * np.sin(np.arange(200) / 25)).astype(int)
    score[truth, np.arange(200)] += 2.5
    assert np.mean(np.argmax(score, axis=0) == truth) < 0.6  # frame by frame it is often lost
    assert np.mean(np.abs(ridge_path(score) - truth) <= 1) > 0.95


def swinging_run(*defects):
    """The paper rig following a ±8 % set-point swing at 0.05 Hz, 30 s at 4 kHz, noise-free."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", GeometryWarning)
        rig = load_preset("paper", {"solver.initial_state": "operating_point"})
    w0 = rig.controller.set_point
    t = np.linspace(0.0, 31.0, 621)
    inputs = ModelInputs(set_point_series=(t, w0 * (1 + 0.08 * np.sin(2 * np.pi * 0.05 * t))))
    damaged = rig.with_overrides({"controller.set_point": 0.0}).with_defects(*defects)
    return rig, simulate(damaged, 30.0, 4000.0, inputs=inputs)


@pytest.fixture(scope="module")
def swinging():
    return swinging_run()


def test_the_tacholess_angle_follows_the_simulated_carrier(swinging):
    rig, run = swinging
    rec = noisy(run, np.random.default_rng(5))  # 20 dB of the AC RMS: the swing dominates it
    angle, source = carrier_angle(rec, rig, 0.544)
    assert source.startswith("tacholess")
    frame = angle_frame(rig, DiagnosisSettings(), run["carrier_angle"], run.fs)
    assert frame.variation == pytest.approx(0.08, abs=0.01)
    truth = smooth_angle(run["carrier_angle"], run.fs, frame.tracking_hz)
    err = angle - truth
    err -= np.median(err)
    inner = slice(int(2 * run.fs), -int(2 * run.fs))
    # the mesh phase (87 × carrier angle) within 0.1 rad: its lines lose < 1 % of their power
    # (measured 0.083 rad)
    assert 87 * np.abs(err[inner]).max() < 0.1


def test_a_speed_channel_gives_the_carrier_angle(swinging, tmp_path):
    import pandas as pd

    _, run = swinging
    w = np.gradient(run["carrier_angle"]) * run.fs
    path = tmp_path / "rec.parquet"
    pd.DataFrame({"time": run["time"], "motor_current": run["motor_current"], "w": w}).to_parquet(path)
    rec = read_recording(path, speed_column="w")
    drift = (rec.carrier_angle - run["carrier_angle"]) - (rec.carrier_angle[0] - run["carrier_angle"][0])
    assert np.abs(drift).max() < 1e-3  # rad over 30 s and 16 carrier turns
    frame = pd.DataFrame({"time": run["time"], "motor_current": run["motor_current"], "w": -w})
    frame.to_parquet(path)
    with pytest.raises(DataError, match="row 1: carrier speed"):
        read_recording(path, speed_column="w")


def test_healthy_swinging_records_keep_the_false_alarm_rate_in_the_angle_domain(swinging):
    rig, run = swinging
    settings = DiagnosisSettings(false_alarm_rate=0.2, realizations=200)
    rng = np.random.default_rng(9)
    alarms = 0
    for _ in range(10):
        rec = noisy(run, rng, angle=True)
        frame = angle_frame(rig, settings, rec.carrier_angle, rec.fs)
        a = analyse(frame.record(rec), rig, settings, 1.0)
        alarms += any(a.statistics[k] > a.thresholds[k] for k in a.statistics)
    assert alarms <= 6  # designed 20 %: binomial(10, 0.2) gives ≤ 6 alarms in 99.9 % of runs


def test_a_swinging_sun_spall_is_found_in_the_angle_domain_and_missed_in_time():
    from epicycle.config import Spall

    rig, run = swinging_run(Spall(gear="sun", tooth=4, depth=4e-6))
    rec = noisy(run, np.random.default_rng(1), angle=True, snr=40)
    settings = DiagnosisSettings()
    frame = angle_frame(rig, settings, rec.carrier_angle, rec.fs)
    in_angle = analyse(frame.record(rec), rig, settings, 1.0)
    in_time = analyse(Recording("time", rec.fs, rec.channels), rig, settings, frame.carrier_hz)
    # measured: ratio 6.2 in the angle domain, 0.8 in time (the swing smears the lines over ±8 %)
    assert in_angle.statistics["sun"] > 3 * in_angle.thresholds["sun"]
    assert in_time.statistics["sun"] < in_time.thresholds["sun"]


def test_diagnose_reports_the_speed_swing(swinging):
    rig, run = swinging
    res = diagnose(noisy(run, np.random.default_rng(4), angle=True), rig)
    assert not res.detected
    lo, hi = res.speed_range_hz
    assert 0.5 * (hi - lo) / res.carrier_hz == pytest.approx(0.08, abs=0.01)
    assert "varying" in res.speed_text and "±" in res.speed_text
