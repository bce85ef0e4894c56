"""Which planet, from the mesh phase of its impacts in the currents: the phase model against the
simulation, and the identification on records it is not told about (start, flanks, phasing)."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from conftest import noisy
from scipy.signal import find_peaks, hilbert

from epicycle import load_preset, simulate
from epicycle.config import Spall
from epicycle.diagnosis import DiagnosisSettings, diagnose
from epicycle.diagnosis.planets import identify_planet, impact_phases, planet_reason
from epicycle.diagnosis.severity import config_at_speed
from epicycle.gears.geometry import planet_tooth_count
from epicycle.io import Recording

SETS = {
    "18/34/86": {"gear_set.ring_teeth": 86},  # equally spaced, cannot be assembled: sun meshes in phase
    "19/17/56": {"gear_set.sun_teeth": 19, "gear_set.planet_teeth": 17, "gear_set.ring_teeth": 56},
}
TEETH = {1: 3, 2: 11, 3: 6}  # the damaged tooth of each planet


def rig(overrides: dict):
    return load_preset(
        "paper", {"solver.initial_state": "operating_point", "gear_set.strict": False, **overrides}
    )


@pytest.fixture(scope="module")
def sequential():
    """The paper rig with 19/17/56 teeth: the planets' meshes at 0, 1/3, 2/3 of a mesh period."""
    return rig(SETS["19/17/56"])


@pytest.mark.parametrize("flank", ["sun", "ring"])
@pytest.mark.parametrize("name", list(SETS))
def test_a_planet_tooth_engages_where_the_phase_model_says(name, flank):
    """A spall on each planet: the simulation's mesh error peaks, and its mesh force dips, at the
    carrier angles where the phase model puts that tooth in the flank's mesh; and it does so at
    the same phase of that planet's own mesh stiffness cycle on every planet, as assembled planets
    must (before the planets' tooth orientation was fixed in the kernel, planets 2 and 3 of
    18/34/86 met their sun mesh a third of a period off the phase planet 1 met its own)."""
    cfg = rig(SETS[name])
    gs = cfg.gear_set
    zp = gs.planet_teeth
    spalls = [Spall(gear="planet", planet=n, tooth=k, depth=5e-6, flank=flank) for n, k in TEETH.items()]
    run = simulate(cfg.with_defects(*spalls), 3.0, 4000.0)
    healthy = simulate(cfg, 3.0, 4000.0)
    theta = run["carrier_angle"]
    stiffness_phase = {}
    for n, tooth in TEETH.items():
        e = run[f"{flank}_mesh_error_{n}"]
        peaks, _ = find_peaks(e, height=0.9 * e.max())
        assert len(peaks) >= 4  # one per planet-tooth cycle (0.38 s at 19/17/56, 0.72 s at 18/34/86)
        count = planet_tooth_count(gs, theta[peaks], n, flank)
        off = (count - (tooth - 1) + zp / 2) % zp - zp / 2  # teeth from the predicted engagement
        np.testing.assert_allclose(off, 0.0, atol=0.03)
        relief = run[f"{flank}_mesh_force_{n}"] - healthy[f"{flank}_mesh_force_{n}"]
        for p in peaks[1:]:  # the mesh force dips (relieved, then ringing) at this engagement
            window = np.flatnonzero(np.abs(theta - theta[p]) < 2 * math.pi / gs.ring_teeth)
            dip = window[np.argmin(relief[window])]
            assert abs(gs.ring_teeth * (theta[dip] - theta[p]) / (2 * math.pi)) < 0.5
            assert relief[dip] < -0.3 * np.max(np.abs(relief))
        k = run[f"{flank}_mesh_stiffness_{n}"]
        stiffness_phase[n] = np.angle(hilbert(k - k.mean())[peaks[1:]])
    for n in (2, 3):
        gap = np.angle(np.exp(1j * (stiffness_phase[n].mean() - stiffness_phase[1].mean())))
        assert abs(gap) / (2 * math.pi) < 0.02, (n, gap / (2 * math.pi))


def test_impact_phases_follow_the_mesh_phases():
    """The planets' impacts are delayed by their own mesh phase: 1/3 apart for 19/17/56, in phase
    for the paper's 18/34/87 (Z_s and Z_r multiples of N = 3), and on the sun flank only of 18/34/86."""
    np.testing.assert_allclose(impact_phases(rig(SETS["19/17/56"])), [[0, 0], [1 / 3, 1 / 3], [2 / 3, 2 / 3]])
    np.testing.assert_allclose(impact_phases(rig({})), 0.0)
    np.testing.assert_allclose(impact_phases(rig(SETS["18/34/86"])), [[0, 0], [0, 1 / 3], [0, 2 / 3]])
    angle = Recording("r", 1000.0, {"generator_current": np.zeros(8)}, np.arange(8.0))
    assert "cannot tell the planets apart" in planet_reason(rig({}), angle)
    assert "0, 0.333, 0.667 on the sun flank" in planet_reason(rig(SETS["19/17/56"]), angle)


@pytest.fixture(scope="module")
def planet2_run(sequential):
    spall = Spall(gear="planet", planet=2, tooth=11, depth=10e-6)
    return simulate(sequential.with_defects(spall), 14.5, 4000.0)


def test_planet_named_whatever_the_record_start(sequential, planet2_run):
    """The same planet-2 spall, the record cropped at 0, 0.5, 1 and 2 s (the carrier angle goes on
    from where it was): planet 2 every time. Before, the synchronous average started at the
    record's first sample and the model's at t = 0, so the planet named moved with the start."""
    rec = noisy(planet2_run, np.random.default_rng(4), angle=True)
    settings = DiagnosisSettings(realizations=60, severity_duration=4.0)
    for start in (0.0, 0.5, 1.0, 2.0):
        i, j = int(start * rec.fs), int((start + 12.0) * rec.fs)
        crop = Recording("crop", rec.fs, {k: v[i:j] for k, v in rec.channels.items()}, rec.carrier_angle[i:j])
        res = diagnose(crop, sequential, settings=settings)
        assert res.location == "planet" and res.planet == 2, (start, res.planet_reason)
        assert res.planet_reason.startswith("identified from the mesh phase")


@pytest.mark.parametrize(("planet", "flank"), [(3, "both"), (1, "ring"), (2, "sun")])
def test_pits_on_either_or_both_flanks_are_named(sequential, planet, flank):
    """A pit on the ring flank, or on both (the sun and the ring contact of one tooth), is named as
    well as one on the sun flank: each planet is fitted with either flank's signature or both
    (before, a sun-flank template only, and a pit on both flanks scored ≈ 0.28 on every planet)."""
    spall = Spall(gear="planet", planet=planet, tooth=5, depth=8e-6, flank=flank)
    run = simulate(sequential.with_defects(spall), 12.0, 4000.0)
    rec = noisy(run, np.random.default_rng(planet), angle=True)
    at_speed = config_at_speed(sequential, float(np.mean(run["carrier_speed"])) / (2 * math.pi))
    named, reason = identify_planet(rec, at_speed, 8e-6, ["motor_current", "generator_current"])
    assert named == planet, reason


def test_planets_in_phase_on_the_damaged_flank_are_not_guessed():
    """18/34/86 equally spaced: the sun meshes are in phase, so a sun-flank pit strikes at the same
    mesh phase on every planet. The currents cannot tell which: no planet is named."""
    cfg = rig(SETS["18/34/86"])
    run = simulate(cfg.with_defects(Spall(gear="planet", planet=2, tooth=9, depth=10e-6)), 12.0, 4000.0)
    rec = noisy(run, np.random.default_rng(9), angle=True)
    at_speed = config_at_speed(cfg, float(np.mean(run["carrier_speed"])) / (2 * math.pi))
    named, reason = identify_planet(rec, at_speed, 10e-6, ["motor_current", "generator_current"])
    assert named is None and "does not single out one planet" in reason


def test_planet_named_while_the_speed_wanders(tmp_path):
    """nrel-5mw driven by a rotor torque varying ±35 % at 0.03 and 0.1 Hz (carrier speed ±16 %
    within the record): the averages follow the carrier angle, the currents' drift is taken out
    before averaging, and the planet is still named (before the drift's removal, a ±16 % record
    left a cycle-boundary artefact that read as planet 1, whatever the damaged planet)."""
    nrel = load_preset("nrel-5mw")
    t = np.arange(0.0, 45.0, 0.05)
    torque = nrel.motor.torque * (
        1 + 0.35 * np.sin(2 * np.pi * 0.03 * t) + 0.35 * np.sin(2 * np.pi * 0.1 * t)
    )
    path = tmp_path / "rotor.csv"
    rows = (f"{a!r},{b!r}" for a, b in zip(t.tolist(), torque.tolist(), strict=True))
    path.write_text("time,torque\n" + "\n".join(rows))
    wandering = nrel.with_overrides({"motor.torque": 0.0, "motor.torque_file": str(path)})
    spall = Spall(gear="planet", planet=3, tooth=4, depth=20e-6)
    run = simulate(wandering.with_defects(spall), 42.0, 2000.0)
    speed = run["carrier_speed"][run.window(2.0)]
    assert np.ptp(speed) / np.mean(speed) > 0.25  # ±13 % or more
    i = int(2.0 * run.fs)
    ripple = 0.08  # the generator current's AC RMS at constant speed, A
    rng = np.random.default_rng(3)
    current = run["generator_current"][i:] + rng.normal(scale=ripple / 10, size=run.time.size - i)
    rec = Recording("wandering", run.fs, {"generator_current": current}, run["carrier_angle"][i:])
    at_speed = config_at_speed(nrel, float(np.mean(speed)) / (2 * math.pi))
    named, reason = identify_planet(rec, at_speed, 20e-6, ["generator_current"])
    assert named == 3, reason


def test_planet_not_named_from_an_angle_without_a_fixed_zero(sequential, planet2_run, tmp_path, capsys):
    """The planet is named from where the impacts fall against the carrier angle, so the angle's
    zero must be the carrier's. The same planet-2 spall, recorded from a moment the carrier stands
    a third of a mesh period past a zero of the sun-flank tooth count: its angle channel names
    planet 2; the angle integrated from its speed channel (zero at the first sample) or from a
    3-pulse tacho (zero at the first pulse), taken as absolute, puts the impacts on another
    planet's phase. The diagnosis withholds the planet for those and for the tacholess estimate,
    and names planet 2 from the speed channel once the zero is stated."""
    from epicycle.cli.app import main
    from epicycle.io import read_recording
    from epicycle.signal.orders import angle_from_speed

    rec = noisy(planet2_run, np.random.default_rng(4), angle=True)
    theta = planet2_run["carrier_angle"]
    z_r = sequential.gear_set.ring_teeth
    window = np.arange(int(1.0 * rec.fs), int(1.2 * rec.fs))
    i = int(window[np.argmin(np.abs((z_r * theta[window] / (2 * math.pi)) % 1 - 1 / 3))])
    rows = slice(i, i + int(12.0 * rec.fs))
    marks = np.mod(theta[rows] - 0.4, 2 * math.pi / 3) < 0.1  # 3 marks per revolution
    columns = {
        "time": np.arange(rows.stop - rows.start) / rec.fs,
        **{k: v[rows] for k, v in rec.channels.items()},
        "carrier_angle": theta[rows],
        "carrier_speed": planet2_run["carrier_speed"][rows],
        "tacho": marks.astype(float),
    }
    path = tmp_path / "planet2.csv"
    table = np.column_stack(list(columns.values()))
    np.savetxt(path, table, delimiter=",", header=",".join(columns), comments="")
    settings = DiagnosisSettings(realizations=60, severity_duration=4.0)

    # the hazard: the speed channel's angle, taken as absolute, puts the impacts on another planet
    speed_angle = angle_from_speed(columns["carrier_speed"], rec.fs)
    as_absolute = Recording("r", rec.fs, {k: columns[k] for k in rec.channels}, speed_angle)
    at_speed = config_at_speed(sequential, float(np.mean(columns["carrier_speed"])) / (2 * math.pi))
    named, reason = identify_planet(as_absolute, at_speed, 10e-6, list(rec.channels))
    assert named not in (None, 2), reason

    true = diagnose(read_recording(path, angle_column="carrier_angle"), sequential, settings=settings)
    assert true.planet == 2 and true.planet_reason.startswith("identified from the mesh phase")
    for kw, source in [
        ({"speed_column": "carrier_speed"}, "speed channel"),
        ({"tacho_column": "tacho", "pulses_per_revolution": 3}, "3-pulse tacho"),
        ({}, "tacholess"),
    ]:
        res = diagnose(read_recording(path, **kw), sequential, settings=settings)
        assert res.location == "planet" and res.planet is None, (source, res.planet_reason)
        withheld = f"planet not named: the carrier angle has no fixed zero ({source})"
        assert res.planet_reason.startswith(withheld)
    stated = replace(settings, planet1_angle_deg=-math.degrees(theta[i]))  # planet 1's angle at the start
    res = diagnose(read_recording(path, speed_column="carrier_speed"), sequential, settings=stated)
    assert res.planet == 2, res.planet_reason

    sets = [a for k, v in SETS["19/17/56"].items() for a in ("--set", f"{k}={v}")]
    code = main(["diagnose", str(path), "--preset", "paper", *sets, "--set", "gear_set.strict=false",
                 "--speed-column", "carrier_speed"])  # fmt: skip
    out = capsys.readouterr().out
    assert code == 0 and "DEFECT on the planet" in out
    assert "planet: — (planet not named: the carrier angle has no fixed zero (speed channel)" in out
