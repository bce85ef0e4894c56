"""Thresholds from healthy baselines of the machine (issue 11 item 2): a machine whose healthy
records carry a line its model does not produce, the record's own noise spectrum, the operating
cells, and the profile-driven healthy model."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from scipy.stats import binom

from epicycle import load_preset, simulate
from epicycle.config import Spall
from epicycle.diagnosis import DiagnosisSettings, analyse, diagnose
from epicycle.diagnosis.angle import angle_frame
from epicycle.diagnosis.baselines import MIN_PER_BIN, Condition, null_from_baselines, select
from epicycle.io import Recording

CHANNELS = ("motor_current", "generator_current")
FAR = 0.1


@pytest.fixture(scope="module")
def paper():
    return load_preset("paper", {"solver.initial_state": "operating_point"})


@pytest.fixture(scope="module")
def runs(paper):
    healthy = simulate(paper, 20.0, 2000.0)
    spall = simulate(paper.with_defects(Spall(gear="sun", tooth=3, depth=4e-6)), 20.0, 2000.0)
    return healthy, spall


def tone_order(paper) -> float:
    """A line of the sun's family the healthy model does not carry: the lower sideband of the
    mesh frequency at the sun's defect frequency (carrier orders)."""
    gs = paper.gear_set
    return gs.ring_teeth - gs.n_planets * gs.ring_teeth / gs.sun_teeth


def machine_record(run, rng, paper, tone: float = 0.25, source: str = "rec") -> Recording:
    """``run`` with white noise at 20 dB and, as an independent generator would put it there, a
    tone locked to the carrier at :func:`tone_order` (amplitude ``tone`` × the noise σ, random
    phase, ±20 % from record to record)."""
    order = tone_order(paper)
    theta = run["carrier_angle"]
    ch = {}
    for k in CHANNELS:
        sigma = np.std(run[k]) / 10
        amp = tone * sigma * rng.uniform(0.8, 1.2)
        line = amp * np.cos(order * theta + rng.uniform(0, 2 * np.pi))
        ch[k] = run[k] + line + rng.normal(scale=sigma, size=run[k].size)
    return Recording(source, run.fs, ch, theta, "angle channel")


def framed(paper, rec, settings):
    frame = angle_frame(paper, settings, rec.carrier_angle, rec.fs)
    return frame, frame.record(rec)


def alarms(paper, given, records, settings) -> int:
    count = 0
    for rec, frame in records:
        a = analyse(frame.record(rec), paper, settings, 1.0, **given, indicators=False)
        count += any(a.statistics[loc] > a.thresholds[loc] for loc in a.statistics)
    return count


def test_baseline_null_keeps_the_rate_where_the_model_null_alarms(paper, runs):
    """Healthy records of a machine carrying a tone on a sun sideband the model lacks: the
    model's null flags most of them, the null from three baselines of the machine keeps the
    designed rate (α = 0.1), and a 4 µm sun spall on that machine is still detected."""
    healthy, spall = runs
    settings = DiagnosisSettings(false_alarm_rate=FAR, realizations=200, seed=3)
    rng = np.random.default_rng(31)
    baselines = [machine_record(healthy, rng, paper, source=f"b{i}") for i in range(3)]
    first = machine_record(healthy, rng, paper)
    frame, in_angle = framed(paper, first, settings)
    model = analyse(in_angle, paper, settings, 1.0)
    tones, families, text = null_from_baselines(
        first, frame, paper, settings, model.families, CHANNELS, baselines, 1
    )
    assert tones is not None and "3 of 3" in text, text
    carried = tones[0][tones[1].max(axis=(0, 1)) > 0]
    assert np.min(np.abs(carried - tone_order(paper))) < 1e-9, carried
    base = analyse(in_angle, paper, settings, 1.0, families=families, tones=tones)
    assert families["sun"].size == model.families["sun"].size - 1  # the tone's line left
    trials = 40
    records = [(machine_record(healthy, rng, paper), frame) for _ in range(trials)]
    for null, a in (("model", model), ("baselines", base)):
        given = {"thresholds": a.thresholds, "families": a.families}
        count = alarms(paper, given, records, settings)
        if null == "model":
            assert count >= 30, count  # the tone alone trips the sun's threshold
        else:  # binomial(40, 0.1): P(X ≥ 12) < 0.2 %
            assert count <= 11, count
            assert binom.sf(count - 1, trials, FAR) > 0.002
    defective = machine_record(spall, rng, paper)
    a = analyse(
        frame.record(defective), paper, settings, 1.0, thresholds=base.thresholds, families=base.families
    )
    assert a.statistics["sun"] > 3 * a.thresholds["sun"]


def test_diagnose_with_baselines_states_its_null_and_falls_back_in_an_empty_cell(paper, runs):
    """End to end: with the machine's baselines a tone-carrying healthy record is not flagged and
    the result says the null came from them; binned so that the record's cell holds one baseline
    (fewer than MIN_PER_BIN), the model's null is used and the result says why."""
    healthy, _ = runs
    rng = np.random.default_rng(5)
    settings = DiagnosisSettings(false_alarm_rate=0.01, realizations=200)
    rec = machine_record(healthy, rng, paper, tone=0.4)
    baselines = [machine_record(healthy, rng, paper, tone=0.4, source=f"b{i}") for i in range(2)]
    res = diagnose(rec, paper, settings=settings, baselines=baselines)
    assert not res.detected, res.statistics
    assert res.null_source.startswith("baselines: 2 of 2"), res.null_source
    # a baseline at 20 % more load in a second bin: the record's cell keeps one baseline
    heavy = replace(baselines[1], channels={k: 1.2 * v for k, v in baselines[1].channels.items()})
    res = diagnose(rec, paper, settings=settings, baselines=[baselines[0], heavy], baseline_bins=2)
    assert res.null_source.startswith("model:") and f"{MIN_PER_BIN} needed" in res.null_source
    assert res.detected and res.location == "sun"  # the model's null alarms on the tone


def test_operating_cells():
    conds = [Condition(0.5, 10.0), Condition(0.52, 10.5), Condition(0.6, 14.0), Condition(0.61, 13.0)]
    assert select(Condition(0.51, 10.2), conds, 2)[0] == [0, 1]
    assert select(Condition(0.6, 13.5), conds, 2)[0] == [2, 3]
    assert select(Condition(0.6, 10.2), conds, 2)[0] == []  # fast but lightly loaded: no baseline
    assert select(Condition(0.9, 10.2), conds, 1)[0] == [0, 1, 2, 3]  # one bin takes all
    chosen, text = select(Condition(0.9, 10.2), conds, 2)
    assert chosen == [] and "outside" in text


@pytest.mark.parametrize("kind", ["pink", "band"])
def test_the_null_keeps_its_rate_on_coloured_noise(paper, runs, kind):
    """1/f noise and noise band-limited around the mesh frequency (plus a floor 30 dB down): the
    default null (white noise; each line's statistic divided by its local floor) keeps the
    designed rate α = 0.2 on 60 records (binomial(60, 0.2): 99.9 % of outcomes ≤ 23) and is not
    uselessly conservative (≥ 2: P(X ≤ 1) < 10⁻⁴). (The null shaped like the record's residual
    spectrum, ``null_noise = "record"``, is checked in tests/test_colour_null.py.)"""
    from scipy.signal import butter, sosfiltfilt

    healthy, _ = runs
    f_m = paper.gear_set.ring_teeth * float(np.mean(healthy["carrier_speed"])) / (2 * math.pi)
    rng = np.random.default_rng(8)

    def noise(n):
        white = rng.normal(size=n)
        if kind == "pink":
            f = np.fft.rfftfreq(n, 1 / healthy.fs)
            x = np.fft.irfft(np.fft.rfft(white) / np.sqrt(np.maximum(f, 0.1)), n)
        else:
            band = butter(4, [0.5 * f_m, 1.6 * f_m], "bandpass", fs=healthy.fs, output="sos")
            x = sosfiltfilt(band, white)
            x = x / np.std(x) + 0.03 * rng.normal(size=n)
        return x / np.std(x)

    def record():
        ch = {k: healthy[k] + np.std(healthy[k]) / 10 * noise(healthy[k].size) for k in CHANNELS}
        return Recording("coloured", healthy.fs, ch, healthy["carrier_angle"], "angle channel")

    settings = DiagnosisSettings(false_alarm_rate=0.2, realizations=300, seed=4)
    frame, in_angle = framed(paper, record(), settings)
    first = analyse(in_angle, paper, settings, 1.0)
    given = {"thresholds": first.thresholds, "families": first.families}
    count = alarms(paper, given, [(record(), frame) for _ in range(60)], settings)
    assert 2 <= count <= 23, count


def test_the_healthy_model_follows_the_records_speed_profile(paper):
    """A record whose set point swings ±8 %: the healthy model behind its null is driven by the
    record's own speed (set-point series from its carrier angle) and follows it to within 0.5 %
    of the mean speed over the record; the healthy record is not flagged and the result says
    which model it used."""
    from epicycle.diagnosis.profile import profile_recording
    from epicycle.diagnosis.swing import swing_inputs, swing_profile

    t, factor = swing_profile(np.random.default_rng(3), 20.0, 0.08)
    cfg, inputs = swing_inputs(paper, t, factor)
    run = simulate(cfg, 20.0, 2000.0, inputs=inputs)
    rng = np.random.default_rng(9)
    ch = {k: run[k] + rng.normal(scale=np.std(run[k]) / 10, size=run[k].size) for k in CHANNELS}
    rec = Recording("swing", run.fs, ch, run["carrier_angle"], "angle channel")
    frame = angle_frame(paper, DiagnosisSettings(), rec.carrier_angle, rec.fs)
    model, text = profile_recording(paper, rec, rec.carrier_angle, frame.tracking_hz, 1000.0, CHANNELS)
    assert "speed profile" in text and model is not None
    from epicycle.signal.orders import smooth_angle, speed_profile

    def speed(angle, fs):
        return speed_profile(smooth_angle(angle, fs, frame.tracking_hz), fs)

    measured = speed(rec.carrier_angle, rec.fs)[::2]
    followed = speed(model.carrier_angle, model.fs)
    core = slice(2000, -2000)  # the filters' edges left out
    n = min(measured.size, followed.size)
    assert np.max(np.abs(followed[:n][core] - measured[:n][core])) < 0.005 * np.mean(measured)
    res = diagnose(rec, paper, settings=DiagnosisSettings(realizations=200))
    assert not res.detected, res.statistics
    assert "speed profile" in res.null_source, res.null_source
