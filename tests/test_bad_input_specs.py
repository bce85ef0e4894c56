"""Bad-input battery, the type side (issue 12, items 3 and 7): configurations, sweep specs, fleet
manifests and a sweep folder's ``cases.json``.

Integers are integers, booleans booleans, strings are not numbers and numbers not strings; a list
is a TOML array. Every case writes its TOML into ``tmp_path`` and runs the command in-process
through :func:`bad_input.refused`: exit 2, one ``error:`` line naming the file and the field, no
traceback, nothing written and the inputs untouched — all before any computation (no cluster is
started, nothing is simulated). Decisions:

* ``n_planets = 3.0`` is refused like ``3.5``: TOML tells 3 from 3.0, and a count written as a
  decimal is more often a value in the wrong field than a count. A grid over an integer field
  gives integers (and must fall on whole numbers).
* ``channels = "motor_current"`` is refused, not read as a one-element list: a string where a
  list belongs is as likely ``"motor_current,generator_current"`` as one name.
* A sweep axis value no case can take is refused with the spec: a wrong type, and for listed
  values and grids a value out of its field's range, or one breaking a rule across fields when its
  axis is the only one. What only some cases cannot take (a rule with other axes swept, a random
  draw past a bound) fails those cases alone, as docs/fleet.md says.
* ``--set`` values are TOML literals (``4``, ``1e9``, ``true``; a bare word is a string), so
  ``--set gear_set.n_planets=4`` and ``--set mesh.sun_stiffness=1e9`` work and
  ``--set solver.rtol=x`` or ``--set mesh.sun_stiffness=.5e9`` (not a TOML number) are refused.
"""

from __future__ import annotations

import shutil
import warnings

import pytest
from bad_input import place, refused

from epicycle.cli.app import main
from epicycle.config import load_config, load_preset
from epicycle.errors import ConfigError, DataError, GeometryWarning
from epicycle.fleet import cases, load_manifest, load_spec
from epicycle.fleet.checks import load_cases, simulated_channel

NREL = 'extends = "nrel-5mw"\n'


# ---------------------------------------------------------------------------- configurations
CONFIGS = {
    "n_planets bool": ("[gear_set]\nn_planets = true\n", "gear_set.n_planets"),
    "n_planets integral float": ("[gear_set]\nn_planets = 3.0\n", "gear_set.n_planets"),
    "n_planets string": ('[gear_set]\nn_planets = "3"\n', "gear_set.n_planets"),
    "sun_teeth decimal": ("[gear_set]\nsun_teeth = 19.5\n", "gear_set.sun_teeth"),
    "strict as string": ('[gear_set]\nstrict = "false"\n', "gear_set.strict"),
    "positions as a string": ('[gear_set]\nplanet_positions_deg = "0,120,240"\n', "planet_positions_deg"),
    "position as a string": (
        '[gear_set]\nplanet_positions_deg = [0.0, "120", 240.0]\n',
        "gear_set.planet_positions_deg[1]",
    ),
    "position as a bool": (
        "[gear_set]\nplanet_positions_deg = [0.0, true, 240.0]\n",
        "gear_set.planet_positions_deg[1]",
    ),
    "stiffness as a string": ('[mesh]\nsun_stiffness = "1.4e10"\n', "mesh.sun_stiffness"),
    "stiffness as a bool": ("[mesh]\nsun_stiffness = true\n", "mesh.sun_stiffness"),
    "backlash as a string": ('[mesh]\nbacklash = "0"\n', "mesh.backlash"),
    "separation as an int": ("[mesh]\ntooth_separation = 1\n", "mesh.tooth_separation"),
    "separation as a string": ('[mesh]\ntooth_separation = "true"\n', "mesh.tooth_separation"),
    "stiffness model as a number": ("[mesh]\nstiffness_model = 1\n", "mesh.stiffness_model"),
    "controller enabled as 0": ("[controller]\nenabled = 0\n", "controller.enabled"),
    "set point as a string": ('[controller]\nset_point = "100"\n', "controller.set_point"),
    "torque file as a number": ("[motor]\ntorque_file = 7\n", "motor.torque_file"),
    "resistance as a string": ('[motor]\nresistance = "0.5"\n', "motor.resistance"),
    "generator enabled as a string": ('[generator]\nenabled = "yes"\n', "generator.enabled"),
    "drive as a number": ("[model]\ndrive = 1\n", "model.drive"),
    "paper_literal as 1": ("[model]\npaper_literal = 1\n", "model.paper_literal"),
    "method as a bool": ("[solver]\nmethod = true\n", "solver.method"),
    "max steps as a decimal": ("[solver]\nmax_steps_per_chunk = 1e6\n", "solver.max_steps_per_chunk"),
    "max steps as a bool": ("[solver]\nmax_steps_per_chunk = true\n", "solver.max_steps_per_chunk"),
    "sensor angle as a string": ('[vibration]\nsensor_angle_deg = "90"\n', "vibration.sensor_angle_deg"),
    "name as a number": ("name = 5\n", "name"),
    "description as a number": ("description = 1.5\n", "description"),
    "section as a number": ("mesh = 5\n", "mesh"),
    "defects as a number": ("defects = 5\n", "defects"),
    "defects as a string": ('defects = "spall"\n', "defects"),
    "defect as a number": ("defects = [5]\n", "defects[0]"),
    "defect tooth decimal": (
        '[[defects]]\nkind = "spall"\ngear = "sun"\ntooth = 2.0\ndepth = 1e-5\n',
        "defects[0].tooth",
    ),
    "defect depth string": (
        '[[defects]]\nkind = "spall"\ngear = "sun"\ntooth = 2\ndepth = "1e-5"\n',
        "defects[0].depth",
    ),
    "defect planet bool": (
        '[[defects]]\nkind = "spall"\ngear = "planet"\nplanet = true\ndepth = 1e-5\n',
        "defects[0].planet",
    ),
    "defect kind as a number": ("[[defects]]\nkind = 3\n", "defects[0]"),
}
CONFIG_COMMANDS = {
    "config show": ["config", "show", "c.toml"],
    "info": ["info", "c.toml"],
    "simulate": ["simulate", "c.toml", "--duration", "0.1", "--fs", "1000", "--out", "run.parquet"],
}


@pytest.mark.parametrize("command", CONFIG_COMMANDS.values(), ids=CONFIG_COMMANDS)
@pytest.mark.parametrize(("text", "field"), CONFIGS.values(), ids=CONFIGS)
def test_a_configuration_of_the_wrong_type_is_refused(tmp_path, capsys, text, field, command):
    (tmp_path / "c.toml").write_text(NREL + text, "utf-8")
    line = refused(capsys, tmp_path, command, field)
    assert "c.toml" in line


SETS = {
    "n_planets true": ("gear_set.n_planets=true", "gear_set.n_planets"),
    "n_planets 3.0": ("gear_set.n_planets=3.0", "gear_set.n_planets"),
    "stiffness quoted": ('mesh.sun_stiffness="1e9"', "mesh.sun_stiffness"),
    "stiffness not TOML": ("mesh.sun_stiffness=.5e9", "mesh.sun_stiffness"),
    "rtol a word": ("solver.rtol=x", "solver.rtol"),
    "rtol quoted": ('solver.rtol="x"', "solver.rtol"),
    "separation 1": ("mesh.tooth_separation=1", "mesh.tooth_separation"),
    "name a number": ("name=2024", "name"),
    "drive a number": ("model.drive=1", "model.drive"),
    "defects a number": ("defects=5", "defects"),
}


@pytest.mark.parametrize(("override", "field"), SETS.values(), ids=SETS)
def test_a_set_override_of_the_wrong_type_is_refused(tmp_path, capsys, override, field):
    refused(capsys, tmp_path, ["config", "show", "--preset", "nrel-5mw", "--set", override], field)


@pytest.mark.parametrize(
    ("override", "shown"),
    [
        ("gear_set.n_planets=4", "n_planets = 4\n"),
        ("mesh.sun_stiffness=1e9", "sun_stiffness = 1000000000.0\n"),
        ("mesh.sun_stiffness=1000000000", "sun_stiffness = 1000000000.0\n"),  # an integer is a number
        ("mesh.tooth_separation=true", "tooth_separation = true\n"),
        ("model.drive=carrier", 'drive = "carrier"\n'),
        ('name="2024"', 'name = "2024"\n'),
    ],
)
def test_set_overrides_are_toml_literals(capsys, override, shown):
    assert main(["config", "show", "--preset", "paper", "--set", override]) == 0
    assert shown in capsys.readouterr().out


@pytest.mark.parametrize(
    ("override", "field"),
    [
        ({"gear_set.n_planets": True}, "gear_set.n_planets"),
        ({"gear_set.n_planets": 3.0}, "gear_set.n_planets"),
        ({"gear_set.ring_teeth": "97"}, "gear_set.ring_teeth"),
        ({"mesh.sun_stiffness": "1.4e10"}, "mesh.sun_stiffness"),
        ({"mesh.ring_stiffness": False}, "mesh.ring_stiffness"),
        ({"mesh.tooth_separation": 0}, "mesh.tooth_separation"),
        ({"solver.method": 45}, "solver.method"),
        ({"name": 7}, "name"),
        ({"gear_set.planet_positions_deg": [0.0, "120", 240.0]}, "gear_set.planet_positions_deg[1]"),
        (
            {"defects": [{"kind": "crack", "gear": "ring", "tooth": "2", "stiffness_loss": 0.3}]},
            "defects[0].tooth",
        ),
        ({"defects": 5}, "defects"),
    ],
)
def test_the_library_raises_a_config_error_naming_the_field(override, field):
    with pytest.raises(ConfigError) as info:
        load_preset("nrel-5mw", override)
    message = str(info.value)
    assert message.startswith(f"preset nrel-5mw: {field}: Input should be")
    assert "\n" not in message


def test_integers_are_numbers_and_arrays_are_lists(tmp_path):
    path = tmp_path / "c.toml"
    path.write_text(
        NREL + "[mesh]\nsun_stiffness = 1400000000\n[gear_set]\nplanet_positions_deg = [0, 120, 240]\n"
    )
    cfg = load_config(path)
    assert cfg.mesh.sun_stiffness == 1.4e9 and isinstance(cfg.mesh.sun_stiffness, float)
    assert cfg.gear_set.planet_positions_deg == (0.0, 120.0, 240.0)
    assert load_config(path).to_toml() == cfg.to_toml()


# ---------------------------------------------------------------------------- sweep specs
SPEC = """name = "t"
[base]
preset = "nrel-5mw"
set = {"solver.initial_state" = "operating_point"}
[run]
duration = 0.3
fs = 1000.0
start = 0.1
[[axes]]
field = "mesh.sun_stiffness"
values = [6e7, 1e8]
[record]
channels = ["generator_current"]
"""


def _spec(old: str = "", new: str = "", top: str = "") -> str:
    assert old in SPEC
    return top + SPEC.replace(old, new, 1)


AXIS = 'field = "mesh.sun_stiffness"\nvalues = [6e7, 1e8]'
SPECS = {
    "file a number": (_spec('preset = "nrel-5mw"', "file = 7"), "base.file"),
    "set a string": (_spec('set = {"solver.initial_state" = "operating_point"}', 'set = "x=1"'), "base.set"),
    "set a number": (_spec('set = {"solver.initial_state" = "operating_point"}', "set = 5"), "base.set"),
    "set a bool value": (
        _spec('"solver.initial_state" = "operating_point"', '"gear_set.n_planets" = true'),
        "gear_set.n_planets",
    ),
    "set a string number": (
        _spec('"solver.initial_state" = "operating_point"', '"mesh.sun_stiffness" = "1e9"'),
        "mesh.sun_stiffness",
    ),
    "duration a bool": (_spec("duration = 0.3", "duration = true"), "run.duration"),
    "duration a string": (_spec("duration = 0.3", 'duration = "0.3"'), "run.duration"),
    "fs a string": (_spec("fs = 1000.0", 'fs = "1000"'), "run.fs"),
    "start a bool": (_spec("start = 0.1", "start = true"), "run.start"),
    "start past the end": (_spec("start = 0.1", "start = 5.0"), "start = 5 s"),
    "start at the end": (_spec("start = 0.1", "start = 0.3"), "start = 0.3 s"),
    "start one sample short": (_spec("start = 0.1", "start = 0.2995"), "start = 0.2995 s"),
    "channels a string": (
        _spec('channels = ["generator_current"]', 'channels = "generator_current"'),
        "record.channels",
    ),
    "channel unknown": (_spec('channels = ["generator_current"]', 'channels = ["bogus"]'), "channels[0]"),
    "channel misspelt": (
        _spec('channels = ["generator_current"]', 'channels = ["generator_current", "motor_curent"]'),
        "channels[1]",
    ),
    "channel of planet 0": (
        _spec('channels = ["generator_current"]', 'channels = ["sun_mesh_force_0"]'),
        "channels[0]",
    ),
    "channel a number": (_spec('channels = ["generator_current"]', "channels = [1]"), "record.channels[0]"),
    "indicators 1": (_spec("[record]\n", "[record]\nindicators = 1\n"), "record.indicators"),
    "signals a string": (_spec("[record]\n", '[record]\nsignals = "yes"\n'), "record.signals"),
    "seed a decimal": (SPEC + "[sampling]\nseed = 1.5\n", "sampling.seed"),
    "seed a bool": (SPEC + "[sampling]\nseed = true\n", "sampling.seed"),
    "n a decimal": (SPEC + "[sampling]\nn = 2.0\n", "sampling.n"),
    "name a number": (_spec('name = "t"', "name = 5"), "name"),
    "axes a number": (_spec(f"[[axes]]\n{AXIS}\n", "", top="axes = 5\n"), "axes"),
    "axis field a number": (_spec('field = "mesh.sun_stiffness"', "field = 5"), "axes[0].field"),
    "axis field unknown": (_spec('field = "mesh.sun_stiffness"', 'field = "mesh.stiffnes"'), "mesh.stiffnes"),
    "values not a list": (_spec("values = [6e7, 1e8]", "values = 6e7"), "axes[0].values"),
    "values strings": (_spec("values = [6e7, 1e8]", 'values = ["6e7", "1e8"]'), "axes[0].values[0]"),
    "value out of range": (_spec("values = [6e7, 1e8]", "values = [6e7, -1e8]"), "axes[0].values[1]"),
    "value out of range, two axes": (
        _spec(
            "values = [6e7, 1e8]\n",
            'values = [6e7, -1e8]\n[[axes]]\nfield = "mesh.backlash"\nvalues = [0.0]\n',
        ),
        "axes[0].values[1]: mesh.sun_stiffness: Input should be greater than 0",
    ),
    "value nan": (_spec("values = [6e7, 1e8]", "values = [6e7, nan]"), "axes[0].values[1]"),
    "grid below range": (
        _spec("values = [6e7, 1e8]", "grid = {start = -6e7, stop = 1e8, num = 3}"),
        "axes[0].grid.start",
    ),
    "count no gear set assembles, the only axis": (
        _spec(AXIS, 'field = "gear_set.n_planets"\nvalues = [3, 7]'),
        "axes[0].values[1]: gear_set: assembly condition violated",
    ),
    "values bools": (_spec("values = [6e7, 1e8]", "values = [true, false]"), "axes[0].values[0]"),
    "grid num decimal": (
        _spec("values = [6e7, 1e8]", "grid = {start = 6e7, stop = 1e8, num = 2.5}"),
        "grid.num",
    ),
    "grid num bool": (
        _spec("values = [6e7, 1e8]", "grid = {start = 6e7, stop = 1e8, num = true}"),
        "grid.num",
    ),
    "grid start string": (
        _spec("values = [6e7, 1e8]", 'grid = {start = "6e7", stop = 1e8, num = 2}'),
        "grid.start",
    ),
    "random low string": (
        _spec("values = [6e7, 1e8]", 'random = {distribution = "uniform", low = "1", high = 2.0}'),
        "random.low",
    ),
    "count as decimals": (
        _spec(AXIS, 'field = "gear_set.n_planets"\nvalues = [3.0, 4.0]'),
        "axes[0].values[0]: gear_set.n_planets",
    ),
    "count as a bool": (_spec(AXIS, 'field = "gear_set.n_planets"\nvalues = [3, true]'), "axes[0].values[1]"),
    "count grid off whole numbers": (
        _spec(AXIS, 'field = "gear_set.n_planets"\ngrid = {start = 3, stop = 4, num = 3}'),
        "axes[0].grid: gear_set.n_planets is an integer",
    ),
    "count drawn uniformly": (
        _spec(AXIS, 'field = "gear_set.n_planets"\nrandom = {distribution = "uniform", low = 3, high = 5}'),
        "axes[0].random: gear_set.n_planets is an integer",
    ),
    "count chosen as a string": (
        _spec(AXIS, 'field = "gear_set.n_planets"\nrandom = {distribution = "choice", values = [3, "4"]}'),
        "axes[0].random.values[1]",
    ),
    "drive not a choice": (
        _spec(AXIS, 'field = "model.drive"\nvalues = ["sun", "moon"]'),
        "axes[0].values[1]",
    ),
    "flag as numbers": (_spec(AXIS, 'field = "mesh.tooth_separation"\nvalues = [0, 1]'), "axes[0].values[0]"),
    "unknown table": (SPEC + "[bogus]\nx = 1\n", "bogus: unknown key"),
    "not TOML": ("[base\npreset = ", "not valid TOML"),
}


@pytest.mark.parametrize(("text", "needle"), SPECS.values(), ids=SPECS)
def test_a_malformed_spec_is_refused_before_any_case(tmp_path, capsys, text, needle):
    (tmp_path / "spec.toml").write_text(text, "utf-8")
    line = refused(capsys, tmp_path, ["sweep", "run", "spec.toml", "--out", "out"], needle)
    assert line.startswith("error: spec.toml: ")


BASES = {
    "defects a number": ('extends = "nrel-5mw"\ndefects = 5\n', "gear.toml: defects"),
    "a string stiffness": (
        'extends = "nrel-5mw"\n[mesh]\nsun_stiffness = "1e9"\n',
        "gear.toml: mesh.sun_stiffness",
    ),
    "a directory": (None, "gear.toml: is a directory"),
    "binary": (b"\x00\xff\xfe binary \x81", "gear.toml: not a text file"),
    "missing": ("", "gear.toml: file not found"),
}


@pytest.mark.parametrize(("content", "needle"), BASES.values(), ids=BASES)
def test_a_bad_base_configuration_names_the_spec_and_the_file(tmp_path, capsys, content, needle):
    (tmp_path / "spec.toml").write_text(_spec('preset = "nrel-5mw"', 'file = "gear.toml"'), "utf-8")
    if content != "":  # "": no file
        place(tmp_path / "gear.toml", content)
    line = refused(capsys, tmp_path, ["sweep", "spec.toml", "--out", "out"], needle)
    assert line.startswith("error: spec.toml: base: ")


@pytest.mark.parametrize("kind", ["directory", "binary"])
@pytest.mark.parametrize("command", ["sweep", "fleet"])
def test_a_spec_or_manifest_that_is_not_a_text_file_is_refused(tmp_path, capsys, kind, command):
    path = tmp_path / "input.toml"
    if kind == "directory":
        path.mkdir()
    else:
        path.write_bytes(b"\x89PNG\r\n\x1a\n\x00\x00\xff")
    args = ["sweep", "run"] if command == "sweep" else ["fleet", "diagnose"]
    line = refused(capsys, tmp_path, [*args, "input.toml", "--out", "out"], "input.toml")
    assert ("is a directory" if kind == "directory" else "not a text file") in line


def test_a_grid_over_an_integer_field_gives_integers(tmp_path):
    spec = tmp_path / "spec.toml"
    spec.write_text(_spec(AXIS, 'field = "gear_set.sun_teeth"\ngrid = {start = 16, stop = 22, num = 3}'))
    got = cases(*load_spec(spec))
    teeth = [c.config["gear_set"]["sun_teeth"] for c in got]
    assert teeth == [16, 19, 22] and all(type(t) is int for t in teeth)
    assert [c.params["gear_set.sun_teeth"] for c in got] == [16, 19, 22]


@pytest.mark.parametrize(
    "axes",
    [
        # 7 planets cannot be assembled with these teeth, but sun_teeth is swept too
        'field = "gear_set.n_planets"\nvalues = [3, 7]\n'
        '[[axes]]\nfield = "gear_set.sun_teeth"\nvalues = [19, 21]',
        # draws cross the bound in their tails: those cases fail alone
        'field = "mesh.backlash"\nrandom = {distribution = "normal", mean = 1e-5, std = 1e-4}',
    ],
    ids=["a rule across swept fields", "random draws past a bound"],
)
def test_a_value_some_cases_cannot_take_is_left_to_those_cases(tmp_path, axes):
    """Rules across fields may hold for some values of the other axes; random draws may cross a
    bound in their tails: such cases fail alone (recorded with the reason), when they run."""
    spec = tmp_path / "spec.toml"
    spec.write_text(_spec(AXIS, axes) + "[sampling]\nn = 4\n" if "random" in axes else _spec(AXIS, axes))
    assert len(cases(*load_spec(spec))) == 4


def test_every_channel_of_a_simulation_may_be_recorded():
    from epicycle.dynamics.simulation import simulate

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", GeometryWarning)
        fixed = load_preset("paper", {"solver.initial_state": "operating_point"})
        free = fixed.replace(
            gear_set=fixed.gear_set.model_copy(
                update={"ring_support": "torsional", "ring_inertia": 1.0, "ring_support_stiffness": 1e7}
            )
        )
    for cfg in (fixed, free):
        res = simulate(cfg, 0.02, 1000.0)
        assert all(simulated_channel(name) for name in res.channels), sorted(
            n for n in res.channels if not simulated_channel(n)
        )
    assert "ring_angle" in simulate(free, 0.02, 1000.0).channels
    for typo in (
        "motor_curent",
        "sun_speed_1",
        "planet_angle",
        "planet_angle_25",
        "planet_angle_01",
        "stored_energy",
    ):
        assert not simulated_channel(typo), typo


# ---------------------------------------------------------------------------- fleet manifests
RECORD = '[[records]]\nfile = "rec.parquet"\n'
MANIFESTS = {
    "file a number": ("[[records]]\nfile = 7\n", "records[0].file"),
    "defaults a number": ("defaults = 5\n" + RECORD, "defaults"),
    "defaults set a string": ('[defaults]\nset = "solver.rtol=1e-6"\n' + RECORD, "defaults.set"),
    "record set a number": (RECORD + "set = 5\n", "records[0].set"),
    "set value a bool": ('[defaults]\nset = {"gear_set.n_planets" = true}\n' + RECORD, "gear_set.n_planets"),
    "set value a string number": (
        '[defaults]\nset = {"mesh.sun_stiffness" = "1e9"}\n' + RECORD,
        "sun_stiffness",
    ),
    "far a word": (RECORD + 'false_alarm_rate = "high"\n', "records[0].false_alarm_rate"),
    "far 5": (RECORD + "false_alarm_rate = 5\n", "records[0].false_alarm_rate"),
    "far 0.5": (RECORD + "false_alarm_rate = 0.5\n", "records[0].false_alarm_rate"),
    "far 0": ("[defaults]\nfalse_alarm_rate = 0\n" + RECORD, "defaults.false_alarm_rate"),
    "far negative": (RECORD + "false_alarm_rate = -0.01\n", "records[0].false_alarm_rate"),
    "far a bool": (RECORD + "false_alarm_rate = true\n", "records[0].false_alarm_rate"),
    "far nan": (RECORD + "false_alarm_rate = nan\n", "records[0].false_alarm_rate"),
    "channels a string": (RECORD + 'channels = "motor_current"\n', "records[0].channels"),
    "channels empty": (RECORD + "channels = []\n", "records[0].channels"),
    "channel unknown": (RECORD + 'channels = ["bogus"]\n', "records[0].channels"),
    "channel not a current": (RECORD + 'channels = ["motor_current", "sun_speed"]\n', "channels[1]"),
    "channel a number": (RECORD + "channels = [1]\n", "records[0].channels[0]"),
    "default channel unknown": ('[defaults]\nchannels = ["torque"]\n' + RECORD, "defaults.channels"),
    "pulses a decimal": (RECORD + "pulses_per_revolution = 1.0\n", "records[0].pulses_per_revolution"),
    "pulses a bool": (RECORD + "pulses_per_revolution = true\n", "records[0].pulses_per_revolution"),
    "pulses zero": (RECORD + "pulses_per_revolution = 0\n", "records[0].pulses_per_revolution"),
    "fs a string": (RECORD + 'fs = "2000"\n', "records[0].fs"),
    "fs zero": (RECORD + "fs = 0\n", "records[0].fs"),
    "time column a number": (RECORD + "time_column = 0\n", "records[0].time_column"),
    "angle column a bool": (RECORD + "angle_column = true\n", "records[0].angle_column"),
    "baseline a number": (RECORD + "baseline = 5\n", "records[0].baseline"),
    "planet angle a string": (RECORD + 'planet1_angle_deg = "90"\n', "records[0].planet1_angle_deg"),
    "preset a number": (RECORD + "preset = 5\n", "records[0].preset"),
    "preset unknown": (RECORD + 'preset = "nrel-10mw"\n', "records[0]: unknown preset"),
    "preset and config": (RECORD + 'preset = "paper"\nconfig = "g.toml"\n', "at most one of preset"),
    "unknown key": (RECORD + "speed = 3\n", "records[0].speed: unknown key"),
    "records a number": ("records = 5\n", "records"),
    "records a table": (
        '[records]\nfile = "rec.parquet"\n',
        "records: [records] is one table: write [[records]]",
    ),
    "records empty": ("records = []\n", "[[records]]"),
    "no records": ('[defaults]\npreset = "paper"\n', "[[records]]"),
    "record without file": (
        '[[records]]\nbaseline = "rec.parquet"\n',
        "records[0].file: required value missing",
    ),
    "second record wrong": (RECORD + "[[records]]\nfile = true\n", "records[1].file"),
    "not TOML": ("[[records]\nfile = 1", "not valid TOML"),
}


@pytest.mark.parametrize(("text", "needle"), MANIFESTS.values(), ids=MANIFESTS)
def test_a_malformed_manifest_is_refused_before_any_record(tmp_path, capsys, text, needle):
    (tmp_path / "fleet.toml").write_text(text, "utf-8")
    (tmp_path / "rec.parquet").write_bytes(b"PAR1 not really")  # never opened: refused before
    line = refused(capsys, tmp_path, ["fleet", "diagnose", "fleet.toml", "--out", "out"], needle)
    assert line.startswith("error: fleet.toml: ")


@pytest.mark.parametrize(
    ("content", "needle"),
    [
        ('extends = "paper"\ndefects = 5\n', "records[0]: "),
        ('extends = "paper"\n[gear_set]\nn_planets = 3.0\n', "gear_set.n_planets"),
        (None, "g.toml: is a directory"),
        (b"\xff\xfe\x00", "g.toml: not a text file"),
    ],
    ids=["defects a number", "count a decimal", "a directory", "binary"],
)
def test_a_bad_record_configuration_names_the_manifest_and_the_record(tmp_path, capsys, content, needle):
    (tmp_path / "fleet.toml").write_text('[defaults]\nconfig = "g.toml"\n' + RECORD, "utf-8")
    place(tmp_path / "g.toml", content)
    line = refused(capsys, tmp_path, ["fleet", "diagnose", "fleet.toml", "--out", "out"], needle)
    assert line.startswith("error: fleet.toml: records[0]: ")


def test_the_message_about_records_prints_the_toml_header_literally(tmp_path, capsys):
    (tmp_path / "fleet.toml").write_text("records = []\n")
    line = refused(capsys, tmp_path, ["fleet", "diagnose", "fleet.toml"], "[[records]]")
    assert 'add a [[records]] entry (file = "RECORD")' in line
    with pytest.raises(ConfigError, match=r"records: none; add a \[\[records\]\] entry"):
        load_manifest(tmp_path / "fleet.toml")


# ---------------------------------------------------------------------------- a folder's cases.json
CASES_JSON = {
    "not JSON": (b"not json", "not valid JSON"),
    "an object": (b"{}", "Input should be a list"),
    "a number": (b"5", "Input should be a list"),
    "entries numbers": (b"[1, 2]", "[0]: Input should be a table of keys and values"),
    "id a number": (b'[{"id": 5, "params": {}}]', "[0].id"),
    "params missing": (b'[{"id": "a1"}]', "[0].params"),
    "unknown key": (b'[{"id": "a1", "params": {}, "x": 1}]', "[0].x"),
    "binary": (b"\xff\xfe\x00\x81", "not a text file"),
    "truncated": (b'[{"id": "a1", "params": {"mesh.backlash": 1e-', "not valid JSON"),
}


@pytest.mark.parametrize("command", ["status", "collect"])
@pytest.mark.parametrize(("content", "needle"), CASES_JSON.values(), ids=CASES_JSON)
def test_a_broken_cases_json_is_one_line(tmp_path, capsys, content, needle, command):
    folder = tmp_path / "out"
    (folder / "cases").mkdir(parents=True)
    (folder / "cases.json").write_bytes(content)
    args = (
        ["sweep", "status", "out"]
        if command == "status"
        else ["sweep", "collect", "out", "--out", "t.parquet"]
    )
    line = refused(capsys, tmp_path, args, needle)
    assert "cases.json" in line


def test_a_cases_json_that_is_a_directory_is_one_line(tmp_path, capsys):
    (tmp_path / "out" / "cases.json").mkdir(parents=True)
    refused(capsys, tmp_path, ["sweep", "status", "out"], "cases.json: is a directory")


def test_load_cases_reads_what_a_sweep_writes(tmp_path):
    from epicycle.fleet.store import write_cases

    assert load_cases(tmp_path) is None
    write_cases(tmp_path, [{"id": "a1", "params": {"mesh.backlash": 1e-5}}])
    assert [(c.id, c.params) for c in load_cases(tmp_path)] == [("a1", {"mesh.backlash": 1e-5})]
    (tmp_path / "cases.json").write_text('[{"id": 1, "params": {}}]')
    with pytest.raises(DataError, match=r"cases.json: \[0\].id: Input should be a valid string"):
        load_cases(tmp_path)


# ---------------------------------------------------------------------------- a short baseline
@pytest.fixture(scope="module")
def records(tmp_path_factory):
    """A 4 s record of the paper rig (5 periods of its lowest defect frequency need 3.6 s) and a
    0.5 s one."""
    from epicycle.dynamics.simulation import simulate

    folder = tmp_path_factory.mktemp("records")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", GeometryWarning)
        cfg = load_preset("paper", {"solver.initial_state": "operating_point"})
    simulate(cfg, 4.0, 2000.0).save(folder / "rec.parquet")
    simulate(cfg, 0.5, 2000.0).save(folder / "short.parquet")
    return folder, cfg


def test_a_baseline_shorter_than_the_record_needs_is_refused(tmp_path, capsys, records):
    folder, cfg = records
    for name in ("rec.parquet", "short.parquet"):
        shutil.copy(folder / name, tmp_path / name)
    args = ["diagnose", "rec.parquet", "--preset", "paper", "--set", "solver.initial_state=operating_point"]
    line = refused(capsys, tmp_path, [*args, "--baseline", "short.parquet"], "--baseline")
    assert "short.parquet: baseline of 0.5 s holds fewer than 5 periods" in line

    from epicycle.diagnosis import diagnose
    from epicycle.io import read_recording

    rec, base = (read_recording(folder / n) for n in ("rec.parquet", "short.parquet"))
    with pytest.raises(DataError, match="baseline of 0.5 s") as info:
        diagnose(rec, cfg, baseline=base)
    assert info.value.parameter == "baseline"
