"""Diagnosis: detection with a calibrated false-alarm rate, localisation, severity, bad data."""

from __future__ import annotations

import dataclasses
import json
import math
from dataclasses import replace

import numpy as np
import pytest
from conftest import noisy

from epicycle import DataError, load_preset, simulate
from epicycle.cli.app import main
from epicycle.config import Crack, Spall
from epicycle.diagnosis import DetectabilityResult, DiagnosisResult, DiagnosisSettings, analyse, diagnose
from epicycle.diagnosis.analysis import LineAnalysis
from epicycle.diagnosis.angle import to_angle_domain
from epicycle.io import Recording, read_recording
from epicycle.results import to_plain


def strict_json(text: str):
    """Parse ``text`` as JSON proper: NaN, Infinity and -Infinity are not JSON."""

    def reject(name):
        raise ValueError(f"not JSON: {name}")

    return json.loads(text, parse_constant=reject)


@pytest.fixture(scope="module")
def paper():
    return load_preset("paper", {"solver.initial_state": "operating_point"})


@pytest.fixture(scope="module")
def healthy_run(paper):
    return simulate(paper, 20.0, 2000.0)


def test_threshold_keeps_its_false_alarm_rate_on_fresh_noise(paper, healthy_run):
    far = 0.1
    settings = DiagnosisSettings(false_alarm_rate=far, realizations=400, seed=11)
    rng = np.random.default_rng(2024)  # records the calibration never saw
    first = analyse(noisy(healthy_run, rng), paper, settings)
    alarms, trials = 0, 150
    for _ in range(trials):
        a = analyse(
            noisy(healthy_run, rng),
            paper,
            settings,
            carrier_hz=first.carrier_hz,
            thresholds=first.thresholds,
            families=first.families,
        )
        alarms += any(a.statistics[loc] > a.thresholds[loc] for loc in a.statistics)
    # binomial(150, 0.1): mean 15, 99.9 % of outcomes ≤ 29. This record is conservative: the mesh
    # harmonics' leakage skirt raises the floors of the sidebands beside them (its planet and ring
    # statistics average 29 and 28 against 33 on white noise), so the rate sits below the design
    # (3 in 150; the same thresholds alarm on 9.98 % of 4000 white-noise records of its length);
    # at least one alarm: a threshold that never alarms is no calibration either
    assert 1 <= alarms <= 29, alarms


def test_analyse_returns_a_frozen_typed_analysis(paper, healthy_run):
    """``analyse`` returns a :class:`LineAnalysis`, not a dict: frozen, with plain-data ``as_dict``
    (strict JSON), its spectra on the resolution it states and a guard over every family line."""
    a = analyse(noisy(healthy_run, np.random.default_rng(5)), paper, DiagnosisSettings(realizations=40))
    assert isinstance(a, LineAnalysis)
    with pytest.raises(dataclasses.FrozenInstanceError):
        a.carrier_hz = 1.0  # type: ignore[misc]
    with pytest.raises(TypeError):
        a.statistics["sun"] = 0.0  # read-only all the way down
    with pytest.raises(ValueError):
        a.families["sun"][0] = 0.0
    data = strict_json(json.dumps(a.as_dict()))
    locations = {"sun", "planet", "ring"}
    assert set(data["statistics"]) == set(data["thresholds"]) == set(data["families"]) == locations
    assert set(data["spectra"]) == {"motor_current", "generator_current"}
    f, p = a.spectra["generator_current"]
    assert f.size == p.size == a.n // 2 + 1 and math.isclose(f[1] - f[0], a.resolution)
    guard = a.guard()
    for lines in a.families.values():
        assert guard[np.rint(lines / a.resolution).astype(int)].all()
    assert a.speed_source.startswith("mesh") and abs(a.carrier_hz * 87 - a.frequencies["mesh"]) < 1e-9


@pytest.mark.parametrize(
    "defect",
    [
        Spall(gear="sun", tooth=5, depth=8e-6),
        Spall(gear="planet", planet=2, tooth=11, depth=15e-6),
        Spall(gear="ring", tooth=40, depth=8e-6),
    ],
    ids=lambda d: d.gear,
)
def test_detects_locates_and_sizes(paper, defect):
    run = simulate(paper.with_defects(defect), 30.0, 4000.0)
    res = diagnose(noisy(run, np.random.default_rng(7)), paper)
    assert res.detected and res.location == defect.gear
    assert res.severity == pytest.approx(defect.depth, rel=0.25)
    # the 95 % interval covers the true depth (measured: 8 µm sun in [7.76, 8.02], 15 µm planet in
    # [14.5, 16.0], 8 µm ring in [7.51, 8.46])
    lo, hi = res.severity_interval
    assert lo <= defect.depth <= hi, (lo, hi)
    # its noise part is the estimate's spread under the record's noise: fresh noise of the test's
    # own level on the true run spreads √(excess power) (the estimate ∝ √power) over a 95 % range of
    # about the noise interval's relative width (the interval draws its noise at the record's whole
    # local floor, which near the planet's and the ring's low lines also holds the run's own
    # deterministic low-frequency background, fixed under the test's fresh noise); the interval
    # adds the model-form part around it. Analysed in the carrier-angle domain, as the diagnosis
    # does (orders, carrier frequency 1).
    rng = np.random.default_rng(100)
    given = dict(carrier_hz=1.0, thresholds=res.thresholds, families=res.families)
    settings = DiagnosisSettings()

    def in_angle(rec):
        return to_angle_domain(rec, paper, settings, res.carrier_hz)[0]

    excess = [analyse(in_angle(noisy(run, rng)), paper, **given).excess[res.location] for _ in range(30)]
    spread = np.ptp(np.quantile(np.sqrt(np.asarray(excess) / np.mean(excess)), [0.025, 0.975]))
    n_lo, n_hi = res.severity_noise_interval
    ratio = ((n_hi - n_lo) / res.severity) / spread
    assert 0.7 < ratio < 2.2, ((n_hi - n_lo) / res.severity, spread)
    assert lo <= n_lo <= res.severity <= n_hi <= hi
    # 18 sun and 87 ring teeth, 3 planets: the meshes are in phase, so a planet's impacts strike at
    # the same mesh phase whichever planet it is, and the diagnosis says it cannot tell
    assert res.planet is None
    if defect.gear == "planet":
        assert "cannot tell the planets apart" in res.planet_reason
    else:
        assert res.planet_reason == f"not applicable: the defect is located on the {defect.gear}"
    assert {"detected", "location", "planet", "severity", "severity_interval", "indicators"} <= set(
        res.as_dict()
    )


def test_planet_identifiability_statement(paper):
    from epicycle.diagnosis.planets import planet_reason

    rec = Recording("r", 1000.0, {"generator_current": np.zeros(8)})
    sequential = paper.with_overrides(SEQUENTIAL)
    assert "0, 0.333, 0.667" in planet_reason(sequential, rec)
    assert "needs a carrier angle" in planet_reason(sequential, rec)
    same = paper.with_overrides(
        {"gear_set.planet_teeth": 33, "gear_set.ring_teeth": 84, "gear_set.strict": False}
    )
    assert "cannot tell the planets apart" in planet_reason(same, rec)
    assert "cannot tell the planets apart" in planet_reason(paper, rec)  # 18/34/87: in phase too


# the paper rig with 19/17/56 teeth: its planets mesh a third of a mesh period apart
SEQUENTIAL = {
    "gear_set.sun_teeth": 19,
    "gear_set.planet_teeth": 17,
    "gear_set.ring_teeth": 56,
    "gear_set.strict": False,
}


@pytest.mark.parametrize(("planet", "tooth"), [(2, 11), (3, 15)])
def test_planet_identified_with_a_carrier_angle(paper, planet, tooth):
    sequential = paper.with_overrides(SEQUENTIAL)
    spall = Spall(gear="planet", planet=planet, tooth=tooth, depth=25e-6)
    run = simulate(sequential.with_defects(spall), 40.0, 4000.0)
    rec = noisy(run, np.random.default_rng(planet))
    res = diagnose(Recording("t", rec.fs, rec.channels, run["carrier_angle"]), sequential)
    assert res.location == "planet" and res.planet == planet
    assert res.planet_reason.startswith("identified from the mesh phase")


def test_healthy_record_is_not_flagged(paper, healthy_run):
    res = diagnose(noisy(healthy_run, np.random.default_rng(99)), paper)
    assert not res.detected and res.location is None and res.severity is None


@pytest.fixture(scope="module")
def ring_with_angle(paper):
    """The diagnosis of a ring spall recorded with a carrier angle."""
    run = simulate(paper.with_defects(Spall(gear="ring", tooth=3, depth=8e-6)), 20.0, 4000.0)
    rec = noisy(run, np.random.default_rng(3))
    return diagnose(Recording(rec.source, rec.fs, rec.channels, run["carrier_angle"]), paper)


def test_tsa_indicators_with_a_carrier_angle(ring_with_angle):
    res = ring_with_angle
    ind = res.indicators["generator_current"]
    assert {"TSA FM0", "TSA FM4", "TSA M6A", "TSA M8A", "TSA NA4", "TSA ER"} <= set(ind)
    assert res.speed_source == "carrier angle" and res.location == "ring"


def test_diagnosis_saves_and_loads_back_equal(tmp_path, ring_with_angle):
    # a ring transducer's windowed averages travel too (this record has none: add two)
    averages = {1: np.linspace(-1.0, 1.0, 32), 2: np.cos(np.arange(32.0))}
    res = dataclasses.replace(ring_with_angle, planet_averages=averages)
    # the THD about f_mesh is NaN here: its 6th harmonic lies above the band-limited Nyquist
    assert math.isnan(res.indicators["generator_current"]["THD % about f_mesh (harmonics 2-6)"])
    data = strict_json(res.to_json())  # valid JSON although the result holds NaN
    assert data["indicators"]["generator_current"]["THD % about f_mesh (harmonics 2-6)"] is None
    back = DiagnosisResult.load(res.save(tmp_path / "diagnosis.json"))
    assert to_plain(back.as_dict()) == to_plain(res.as_dict())
    assert math.isnan(back.indicators["generator_current"]["THD % about f_mesh (harmonics 2-6)"])
    for name, (f, p) in res.spectrum.items():
        np.testing.assert_array_equal(back.spectrum[name][0], f)
        np.testing.assert_array_equal(back.spectrum[name][1], p)
    assert set(back.planet_averages) == {1, 2}
    np.testing.assert_array_equal(back.planet_averages[2], averages[2])
    assert (back.severity, back.severity_interval, back.crack_equivalent) == (
        res.severity,
        res.severity_interval,
        res.crack_equivalent,
    )
    assert back.settings == res.settings and back.to_markdown() == res.to_markdown()
    with pytest.raises(DataError, match="not a saved detectability result"):
        DetectabilityResult.load(tmp_path / "diagnosis.json")
    fig = back.plot()  # two current spectra and the planets' averages
    assert len(fig.axes) == 3


def _write(path, text):
    path.write_text(text, "utf-8")
    return path


@pytest.mark.parametrize(
    ("content", "message"),
    [
        ("time,generator_current\n0,1\n0.1,2\n", "missing channel 'motor_current'"),
        ("time,motor_current\n0,1\n0.1,x\n0.2,1\n", "channel 'motor_current', row 2: not a number"),
        ("time,motor_current\n0,1\n0.1,\n0.2,1\n", "channel 'motor_current', row 2: empty or NaN"),
        ("time,motor_current\n0,1\n0.2,2\n0.1,1\n", "channel 'time', row 3: time does not increase"),
        ("time,motor_current\n0,1\n0.1,2\n0.25,1\n0.35,2\n", "row 3: non-uniform sampling"),
    ],
)
def test_bad_data_errors(tmp_path, content, message):
    path = _write(tmp_path / "rec.csv", content)
    with pytest.raises(DataError, match=message):
        read_recording(path, channels=["motor_current"])


@pytest.mark.parametrize(
    "content",
    [
        "time,generator_current\n0,1\n0.1,2\n",
        "time,motor_current\n0,1\n0.1,x\n0.2,1\n",
        "time,motor_current\n0,1\n0.1,\n0.2,1\n",
        "time,motor_current\n0,1\n0.2,2\n0.1,1\n",
        "time,motor_current\n0,1\n0.1,2\n0.25,1\n0.35,2\n",
    ],
)
def test_cli_bad_data_exit_2_and_nothing_written(tmp_path, capsys, content):
    path = _write(tmp_path / "rec.csv", content)
    report = tmp_path / "report.md"
    code = main(
        ["diagnose", str(path), "--preset", "paper", "--channels", "motor_current", "--out", str(report)]
    )
    err = [ln for ln in capsys.readouterr().err.splitlines() if ln.startswith("error:")]
    assert code == 2 and len(err) == 1 and str(path) in err[0]
    assert not report.exists()


def test_cli_reports_severity_and_te_area_of_a_defect(tmp_path, capsys, paper):
    run = simulate(paper.with_defects(Spall(gear="ring", tooth=12, depth=12e-6)), 30.0, 4000.0)
    path = tmp_path / "rec.parquet"
    run.save(path)
    assert main(["diagnose", str(path), "--preset", "paper"]) == 0
    out = capsys.readouterr().out
    assert "DEFECT on the ring" in out
    assert "severity (equivalent depth of a 10° raised-cosine spall" in out
    assert "TE area per engagement (shape-independent):" in out and "µm·mm" in out


def test_short_record_and_cli_errors(tmp_path, capsys, paper):
    run = simulate(paper, 1.0, 2000.0)
    short = tmp_path / "short.parquet"
    run.save(short)
    with pytest.raises(DataError, match="fewer than 5 periods"):
        diagnose(read_recording(short), paper)
    report = tmp_path / "diag.md"
    code = main(["diagnose", str(short), "--preset", "paper", "--out", str(report)])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and err[-1].startswith("error:") and "fewer than 5 periods" in err[-1]
    assert not report.exists()  # nothing written
    bad = _write(tmp_path / "bad.csv", "time,motor_current\n0,1\n0.1,x\n")
    code = main(["diagnose", str(bad), "--preset", "paper", "--channels", "motor_current"])
    assert code == 2 and "row 2" in capsys.readouterr().err
    code = main(["diagnose", str(tmp_path / "none.csv"), "--preset", "paper"])
    assert code == 2 and "file not found" in capsys.readouterr().err


def test_cli_diagnose_json_and_png(tmp_path, capsys, paper):
    run = simulate(paper.with_defects(Spall(gear="sun", tooth=2, depth=8e-6)), 20.0, 2000.0)
    rec = noisy(run, np.random.default_rng(4))
    path = tmp_path / "run.parquet"
    replace(run, channels={**run.channels, **rec.channels}).save(path)  # results are frozen
    png, md = tmp_path / "d.png", tmp_path / "d.md"
    code = main(
        [
            "diagnose",
            str(path),
            "--preset",
            "paper",
            "--json",
            "--png",
            str(png),
            "--out",
            str(md),
            "--angle-column",
            "carrier_angle",
        ]
    )
    data = strict_json(capsys.readouterr().out)  # valid JSON: the NaN indicators are null
    assert code == 0 and data["detected"] and data["location"] == "sun"
    assert DiagnosisResult.from_dict(data).location == "sun"
    assert png.read_bytes()[:4] == b"\x89PNG" and "defect detected on the sun" in md.read_text()


def test_reads_mat_and_tdms(tmp_path):
    import scipy.io
    from nptdms import ChannelObject, TdmsWriter

    t = np.arange(1000) / 1000.0
    x = np.sin(2 * np.pi * 5 * t)
    scipy.io.savemat(tmp_path / "r.mat", {"time": t, "generator_current": x})
    rec = read_recording(tmp_path / "r.mat", channels=["generator_current"])
    assert rec.fs == pytest.approx(1000.0) and np.allclose(rec["generator_current"], x)
    with TdmsWriter(tmp_path / "r.tdms") as w:
        w.write_segment(
            [ChannelObject("currents", "generator_current", x, properties={"wf_increment": 0.001})]
        )
    rec = read_recording(tmp_path / "r.tdms", channels=["currents/generator_current"])
    assert rec.fs == pytest.approx(1000.0) and np.allclose(rec["currents/generator_current"], x)
    t3 = np.arange(3000) / 1000.0
    pulses = (np.mod(t3 * 2.5, 1.0) < 0.05).astype(float)  # 2.5 carrier revolutions per second
    np.savetxt(
        tmp_path / "p.csv", np.c_[t3, np.sin(t3), pulses], delimiter=",", header="time,i,tacho", comments=""
    )
    rec = read_recording(tmp_path / "p.csv", channels=["i"], tacho_column="tacho")
    slope = np.polyfit(t3, rec.carrier_angle, 1)[0]
    assert slope == pytest.approx(2 * np.pi * 2.5, rel=1e-3)


def test_own_lines_exclude_what_another_locations_impact_comb_reaches(paper):
    """Z_s/Z_p/Z_r = 18/33/84, N = 3: the sun's lines are multiples of f_m/6; a planet's impact comb
    covers every multiple of f_m/33 and the ring's every multiple of f_m/28, so a sun line j·f_m/6
    is shared exactly when 2 | j (f_m/3 = 11·f_m/33) or 3 | j (f_m/2 = 14·f_m/28). The planet's and
    the ring's own lines are all their own here."""
    from epicycle.diagnosis.lines import exclusive_lines, line_families

    cfg = paper.with_overrides(
        {"gear_set.planet_teeth": 33, "gear_set.ring_teeth": 84, "gear_set.strict": False}
    )
    f_c, fs, resolution = 0.56, 400.0, 1 / 60
    families, ff = line_families(cfg, f_c, fs, resolution, DiagnosisSettings())
    own = exclusive_lines(cfg, families, ff["mesh"], resolution)
    j = np.rint(families["sun"] / (ff["mesh"] / 6)).astype(int)
    np.testing.assert_allclose(families["sun"], j * ff["mesh"] / 6, rtol=1e-12)
    np.testing.assert_array_equal(own["sun"], (j % 2 != 0) & (j % 3 != 0))
    assert own["sun"].any() and not own["sun"].all()
    assert own["planet"].all() and own["ring"].all()


@pytest.mark.parametrize(
    "crack",
    [
        Crack(gear="sun", tooth=4, stiffness_loss=0.3),
        Crack(gear="planet", planet=2, tooth=8, stiffness_loss=0.5),
    ],
    ids=lambda c: c.gear,
)
def test_a_crack_is_sized_as_an_equivalent_crack_too(paper, crack):
    run = simulate(paper.with_defects(crack), 30.0, 4000.0)
    res = diagnose(noisy(run, np.random.default_rng(3)), paper)
    assert res.detected and res.location == crack.gear
    loss, lo, hi = res.crack_equivalent
    assert loss == pytest.approx(crack.stiffness_loss, rel=0.25)
    # the documented "same relative interval" as the spall depth's (noise only: it does not cover
    # the model-form error, e.g. a planet crack of 0.50 comes back as 0.56 [0.555, 0.567])
    d_lo, d_hi = res.severity_interval
    assert (lo / loss, hi / loss) == pytest.approx((d_lo / res.severity, d_hi / res.severity), rel=1e-12)
    assert res.as_dict()["crack_equivalent"] == [loss, lo, hi]
    assert "If it is a root crack: stiffness loss" in res.to_markdown()


def test_line_shape_tells_the_pulse_width_not_spall_from_crack(paper):
    """A spall and a root crack both change the mesh force by a pulse of the window's shape (error
    × k, or stiffness loss × static deflection), so the currents see the pulse's width, not its
    cause: a spall as wide as the crack's engagement has the crack's line shape, a 10° spall not.
    This is why the diagnosis reports an equivalent of each instead of a type."""
    from epicycle.config import Crack
    from epicycle.diagnosis.lines import decimate, line_families, lobe_powers
    from epicycle.gears.geometry import contact_ratios
    from epicycle.signal import psd

    width = contact_ratios(paper.gear_set)[0] * 360 / paper.gear_set.sun_teeth
    lobes = []
    for defects in (
        (),
        (Crack(gear="sun", tooth=4, stiffness_loss=0.2),),
        (Spall(gear="sun", tooth=4, depth=3e-6, width_deg=width),),
        (Spall(gear="sun", tooth=4, depth=3e-6),),
    ):
        run = simulate(paper.with_defects(*defects), 20.0, 2000.0)
        f_c = float(np.mean(run["carrier_speed"][run.window(2.0)])) / (2 * np.pi)
        x, rate = decimate(run["generator_current"], run.fs, 2.6 * paper.gear_set.ring_teeth * f_c)
        f, p = psd(x, rate)
        families, _ = line_families(paper, f_c, rate, rate / x.size, DiagnosisSettings())
        lobes.append(lobe_powers(f, p, families["sun"]))
    shapes = [v - lobes[0] for v in lobes[1:]]  # what the defect adds to the healthy lines
    cos = [float(np.dot(shapes[0], s) / np.linalg.norm(shapes[0]) / np.linalg.norm(s)) for s in shapes[1:]]
    # measured: 0.980 and 0.357; what is left between the equal widths is second order (the
    # stiffness pulse acts on the dynamic deflection, the error pulse through k(φ))
    assert cos[0] > 0.95 and cos[1] < 0.6, cos


def test_the_length_check_speaks_revolutions_in_the_angle_domain(paper):
    """A record resampled to the carrier angle is measured in revolutions and its lines in carrier
    orders (carrier_hz = 1): the refusal said "1.61 s … (3 Hz)" for 1.61 revolutions and order 3."""
    from epicycle.diagnosis.analysis import check_length
    from epicycle.io import Recording

    rec = Recording("grid", 512.0, {"motor_current": np.zeros(512)})  # one revolution
    angle_units = r"revolutions holds .* carrier orders\): need ≥ \S+ carrier revolutions"
    with pytest.raises(DataError, match=angle_units):
        check_length(rec, paper, 1.0)
    with pytest.raises(DataError, match=r" s holds .* Hz\): need ≥ \S+ s$"):
        check_length(rec, paper, 0.7)
