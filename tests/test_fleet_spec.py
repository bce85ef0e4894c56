"""Sweep specs and fleet manifests: validation (one-line ConfigError, nothing written) and case
identity. No dask: nothing here starts a cluster."""

from __future__ import annotations

import itertools
import math
import re

import pytest
from fleet_helpers import write_spec

from epicycle.cli.app import main
from epicycle.errors import ConfigError
from epicycle.fleet import cases, fleet_diagnose, load_manifest, load_spec, record_tasks


def _ids(spec_path):
    return [c.id for c in cases(*load_spec(spec_path))]


def _one_error_line(capsys) -> str:
    """The one error line of a command (warnings about the preset aside), and no traceback."""
    text = capsys.readouterr().err
    lines = [ln for ln in text.splitlines() if ln.strip() and not ln.startswith("warning:")]
    assert len(lines) == 1 and lines[0].startswith("error:") and "Traceback" not in text, lines
    return lines[0]


# ---------------------------------------------------------------------------- case identity
def test_identical_specs_in_different_files_give_identical_cases(tmp_path):
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    a = _ids(write_spec(tmp_path / "a", name="one.toml"))
    b = _ids(write_spec(tmp_path / "b", name="other.toml"))
    assert a == b and len(a) == 6 and len(set(a)) == 6


@pytest.mark.parametrize(
    ("change", "kwargs"),
    [
        ("run", {"duration": 0.6}),
        ("record", {"record": "signals = true"}),
        ("axis", {"num": 3}),
    ],
)
def test_a_changed_parameter_changes_the_id(tmp_path, change, kwargs):
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    ref = load_spec(write_spec(tmp_path / "a"))
    other = load_spec(write_spec(tmp_path / "b", **kwargs))
    ref_ids = {c.id: c.params for c in cases(*ref)}
    other_cases = cases(*other)
    if change == "axis":  # a finer grid keeps its end points: those cases are the same cases
        same = {c.id for c in other_cases if c.id in ref_ids}
        assert {ref_ids[i]["controller.set_point"] for i in same} == {16.0, 22.0}
        assert len(same) == 6 and len(other_cases) == 9
    else:
        assert not {c.id for c in other_cases} & set(ref_ids)


def test_the_id_depends_on_values_not_on_their_order_in_the_axis(tmp_path):
    (tmp_path / "a").mkdir()
    path = write_spec(tmp_path / "a")
    text = path.read_text().replace("values = [6e7, 1e8, 1.5e8]", "values = [1.5e8, 6e7, 1e8]")
    (tmp_path / "b").mkdir()
    (tmp_path / "b" / "spec.toml").write_text(text)
    a, b = cases(*load_spec(path)), cases(*load_spec(tmp_path / "b" / "spec.toml"))
    assert [c.id for c in a] != [c.id for c in b]
    assert {c.id: c.params for c in a} == {c.id: c.params for c in b}


def test_a_case_sets_its_parameters_in_its_configuration(tmp_path):
    for c in cases(*load_spec(write_spec(tmp_path))):
        assert c.config["mesh"]["sun_stiffness"] == c.params["mesh.sun_stiffness"]
        assert c.config["controller"]["set_point"] == c.params["controller.set_point"]


def test_grid_axes_include_their_end_points_and_log_grids_have_a_constant_ratio(tmp_path):
    extra = (
        '[[axes]]\nfield = "mesh.damping_ratio"\ngrid = {start = 0.01, stop = 0.16, num = 5, log = true}\n'
    )
    got = cases(*load_spec(write_spec(tmp_path, num=4, extra=extra)))
    sp = sorted({c.params["controller.set_point"] for c in got})
    assert sp[0] == 16.0 and sp[-1] == 22.0 and len(sp) == 4
    assert max(b - a for a, b in itertools.pairwise(sp)) == pytest.approx(2.0)
    zeta = sorted({c.params["mesh.damping_ratio"] for c in got})
    assert zeta[0] == pytest.approx(0.01) and zeta[-1] == pytest.approx(0.16)
    assert [b / a for a, b in itertools.pairwise(zeta)] == pytest.approx([2.0] * 4)


def test_random_axes_are_seeded(tmp_path):
    extra = (
        '[[axes]]\nfield = "mesh.damping_ratio"\nrandom = {distribution = "uniform", low = 0.02, '
        "high = 0.08}\n[sampling]\nseed = {seed}\nn = 4\n"
    )
    spec, base = load_spec(write_spec(tmp_path, name="s5.toml", extra=extra.replace("{seed}", "5")))
    a, b = cases(spec, base), cases(spec, base)
    assert len(a) == 3 * 2 * 4 and [c.id for c in a] == [c.id for c in b]
    draws = {c.params["mesh.damping_ratio"] for c in a}
    assert len(draws) == 4 and all(0.02 <= d <= 0.08 for d in draws)
    other = cases(*load_spec(write_spec(tmp_path, name="s6.toml", extra=extra.replace("{seed}", "6"))))
    assert not {c.params["mesh.damping_ratio"] for c in other} & draws


def test_repeated_random_draws_are_one_case(tmp_path):
    extra = (
        '[[axes]]\nfield = "mesh.damping_ratio"\nrandom = {distribution = "choice", values = [0.02, 0.05]}\n'
        "[sampling]\nseed = 1\nn = 20\n"
    )
    got = cases(*load_spec(write_spec(tmp_path, num=1, extra=extra)))
    assert len(got) == 3 * 2  # 20 draws of two values: each combination once
    assert len({c.id for c in got}) == len(got)


# ---------------------------------------------------------------------------- malformed sweep specs
@pytest.mark.parametrize(
    ("extra", "message"),
    [
        ('[[axes]]\nfield = "mesh.no_such_field"\nvalues = [1]\n', "unknown field 'mesh.no_such_field'"),
        ('[[axes]]\nfield = "mesh.backlash"\nvalues = []\n', "empty values list"),
        ('[[axes]]\nfield = "mesh.backlash"\nvalues = [1e-5, 2e-5, 1e-5]\n', "duplicate value 1e-05"),
        (
            '[[axes]]\nfield = "mesh.backlash"\nrandom = {distribution = "gamma", low = 1, high = 2}\n',
            "distribution",
        ),
        (
            '[[axes]]\nfield = "mesh.backlash"\nrandom = {distribution = "uniform", low = 3, high = 2}\n',
            "must be below",
        ),
        ("[bogus]\nx = 1\n", "bogus: unknown key"),
    ],
)
def test_malformed_spec_fails_before_any_case(tmp_path, capsys, extra, message):
    spec_path = write_spec(tmp_path, extra=extra)
    with pytest.raises(ConfigError, match=message):
        load_spec(spec_path)
    out = tmp_path / "out"
    code = main(["sweep", str(spec_path), "--out", str(out)])
    assert code == 2 and message.split("'")[0] in _one_error_line(capsys)
    assert not out.exists()  # nothing started


@pytest.mark.parametrize(
    ("old", "new", "field"),
    [
        ('preset = "paper"', "file = 7", "base.file"),
        ('set = {"solver.initial_state" = "operating_point"}', 'set = "solver.initial_state"', "base.set"),
        ("duration = 0.5", 'duration = "long"', "run.duration"),
        (
            'channels = ["generator_current", "sun_speed"]',
            'channels = "generator_current"',
            "record.channels",
        ),
        ("values = [6e7, 1e8, 1.5e8]", "values = 6e7", "axes[0].values"),
        ("num = 2", "num = 2.5", "axes[1].grid.num"),
    ],
)
def test_wrong_types_in_a_spec_name_the_field(tmp_path, capsys, old, new, field):
    spec_path = write_spec(tmp_path)
    text = spec_path.read_text()
    assert old in text
    spec_path.write_text(text.replace(old, new, 1))
    with pytest.raises(ConfigError, match=f"^{re.escape(str(spec_path))}: .*{re.escape(field)}"):
        load_spec(spec_path)
    out = tmp_path / "out"
    assert main(["sweep", "run", str(spec_path), "--out", str(out)]) == 2
    assert field in _one_error_line(capsys) and not out.exists()


def _unreadable(tmp_path, kind):
    path = tmp_path / "input.toml"
    if kind == "directory":
        path.mkdir()
    elif kind == "binary":
        path.write_bytes(b"\xff\xfe\x00\x81 binary")
    elif kind == "not TOML":
        path.write_text("[base\npreset = ")
    messages = {"missing": "file not found", "directory": "is a directory", "binary": "not a text file"}
    return path, messages.get(kind, "not valid TOML")


@pytest.mark.parametrize("kind", ["missing", "directory", "binary", "not TOML"])
def test_an_unreadable_spec_or_manifest_names_the_file(tmp_path, capsys, kind):
    path, message = _unreadable(tmp_path, kind)
    for load in (load_spec, load_manifest):
        with pytest.raises(ConfigError, match=f"^{path}: {message}"):
            load(path)
    out = tmp_path / "out"
    for argv in (["sweep", "run", str(path)], ["fleet", "diagnose", str(path)]):
        assert main([*argv, "--out", str(out)]) == 2
        assert str(path) in _one_error_line(capsys)
    assert not out.exists()


# ---------------------------------------------------------------------------- fleet manifests
MANIFEST = '[defaults]\npreset = "paper"\nfalse_alarm_rate = 0.02\n[[records]]\nfile = "a.parquet"\n'


@pytest.mark.parametrize(
    ("text", "field"),
    [
        ("[[records]]\nfile = 7\n", "records[0].file"),
        ('defaults = 5\n[[records]]\nfile = "a.parquet"\n', "defaults"),
        ('[defaults]\nset = "solver.initial_state"\n[[records]]\nfile = "a.parquet"\n', "defaults.set"),
        ('[[records]]\nfile = "a.parquet"\nfalse_alarm_rate = "high"\n', "records[0].false_alarm_rate"),
        ('[[records]]\nfile = "a.parquet"\nfalse_alarm_rate = 0.5\n', "records[0].false_alarm_rate"),
        (
            '[defaults]\nfalse_alarm_rate = 0.0\n[[records]]\nfile = "a.parquet"\n',
            "defaults.false_alarm_rate",
        ),
        ('[[records]]\nfile = "a.parquet"\nchannels = "motor_current"\n', "records[0].channels"),
        ('[[records]]\nfile = "a.parquet"\nspeed = 3\n', "records[0].speed: unknown key"),
        ('[[records]]\nbaseline = "a.parquet"\n', "records[0].file: required value missing"),
        ('[defaults]\npreset = "paper"\n', "records: none; add a [[records]] entry"),
        ("records = []\n", "records"),
        ('[[records]]\nfile = "a.parquet"\npreset = "paper"\nconfig = "g.toml"\n', "at most one of preset"),
    ],
)
def test_a_malformed_manifest_names_the_field_and_writes_nothing(tmp_path, capsys, text, field):
    manifest = tmp_path / "fleet.toml"
    manifest.write_text(text)
    out = tmp_path / "out"
    with pytest.raises(ConfigError, match=f"^{manifest}: ") as err:
        fleet_diagnose(manifest, out)
    assert field in str(err.value) and "\n" not in str(err.value)
    assert main(["fleet", "diagnose", str(manifest), "--out", str(out)]) == 2
    assert field in _one_error_line(capsys)
    assert not out.exists()


def test_an_invalid_record_configuration_fails_before_anything_runs(tmp_path, capsys):
    manifest = tmp_path / "fleet.toml"
    manifest.write_text('[defaults]\nset = {"gear_set.sun_teeth" = -3}\n[[records]]\nfile = "a.parquet"\n')
    out = tmp_path / "out"
    assert main(["fleet", "diagnose", str(manifest), "--out", str(out)]) == 2
    assert "sun_teeth" in _one_error_line(capsys) and not out.exists()


def test_records_take_the_defaults_unless_they_say_otherwise(tmp_path):
    (tmp_path / "g.toml").write_text('extends = "nrel-5mw"\n')
    manifest = tmp_path / "fleet.toml"
    manifest.write_text(
        MANIFEST
        + '[[records]]\nfile = "b.parquet"\nfalse_alarm_rate = 0.001\nconfig = "g.toml"\n'
        + '[[records]]\nfile = "/data/c.parquet"\nchannels = ["motor_current"]\n'
    )
    a, b, c = record_tasks(load_manifest(manifest), tmp_path, tmp_path / "out")
    assert [t["far"] for t in (a, b, c)] == [0.02, 0.001, 0.02]
    assert a["config"]["gear_set"]["sun_teeth"] != b["config"]["gear_set"]["sun_teeth"]  # paper, NREL
    assert a["config"] == c["config"]
    assert a["file"] == str(tmp_path / "a.parquet") and c["file"] == "/data/c.parquet"
    assert c["read"]["channels"] == ["motor_current"] and a["read"]["channels"] is None
    assert len({a["id"], b["id"], c["id"]}) == 3
    again = record_tasks(load_manifest(manifest), tmp_path, tmp_path / "elsewhere")
    assert [t["id"] for t in again] == [a["id"], b["id"], c["id"]]


def test_an_edited_record_file_is_a_new_case(tmp_path):
    manifest = tmp_path / "fleet.toml"
    manifest.write_text(MANIFEST)
    record = tmp_path / "a.parquet"
    record.write_bytes(b"one")
    first = record_tasks(load_manifest(manifest), tmp_path, tmp_path)[0]["id"]
    record.write_bytes(b"second version")
    assert record_tasks(load_manifest(manifest), tmp_path, tmp_path)[0]["id"] != first
    assert math.isclose(load_manifest(manifest).entries()[0].false_alarm_rate, 0.02)
