"""Bad output paths, bad numeric options and Rich markup in user text, across every command (issue 12).

Each refused case asserts the error contract (tests/bad_input.py::refused): exit 2, one ``error:``
line naming the option (or the file), no traceback, nothing under the working folder written or
changed. The expensive entry points are replaced by functions that fail the test, so a case also
shows that the refusal came before any computation. Then: output files follow the umask, a replaced
file keeps its mode, and a write that fails leaves the file it would replace as it was.
"""

from __future__ import annotations

import errno
import importlib
import os
import shutil
from pathlib import Path

import pytest
from bad_input import refused

from epicycle.cli.app import main

# ---------------------------------------------------------------------------- the working folder


@pytest.fixture(scope="session")
def results(tmp_path_factory) -> Path:
    """A short simulation (``run.parquet``, 50 samples), a two-row one and a sweep folder with one
    finished row: made once, copied into each test's folder."""
    from epicycle import load_preset, simulate
    from epicycle.fleet.store import write_cases, write_row

    folder = tmp_path_factory.mktemp("results")
    cfg = load_preset("paper", {"solver.initial_state": "operating_point"})
    simulate(cfg, 0.05, 1000.0).save(folder / "run.parquet")
    simulate(cfg, 0.0015, 1000.0).save(folder / "two.parquet")
    sw = folder / "sw"
    write_cases(sw, [{"id": "c1", "params": {"mesh.sun_stiffness": 1e8}}])
    row = {"case_id": "c1", "status": "ok", "reason": "", "param.mesh.sun_stiffness": 1e8}
    write_row(sw, {**row, "wall_time_s": 0.1, "out.sun_speed.rms": 1.0})
    return folder


SPEC = """name = "t"
[base]
preset = "paper"
[run]
duration = 0.1
fs = 1000.0
[[axes]]
field = "mesh.sun_stiffness"
values = [6e7, 1e8]
"""

MANIFEST = '[defaults]\npreset = "paper"\n[[records]]\nfile = "run.parquet"\n'


@pytest.fixture
def work(tmp_path, results, monkeypatch) -> Path:
    """A folder with results, a sweep spec, a fleet manifest, a plain file and a folder; every
    expensive entry point replaced by one that fails the test."""
    for name in ("run.parquet", "two.parquet"):
        shutil.copy(results / name, tmp_path / name)
    shutil.copytree(results / "sw", tmp_path / "sw")
    (tmp_path / "spec.toml").write_text(SPEC, "utf-8")
    (tmp_path / "fleet.toml").write_text(MANIFEST, "utf-8")
    (tmp_path / "afile.txt").write_text("not a folder\n", "utf-8")
    (tmp_path / "adir").mkdir()
    (tmp_path / "adir" / "keep.txt").write_text("kept\n", "utf-8")

    def computed(*args, **kwargs):
        raise AssertionError("the computation started before the input was refused")

    for module, name in (
        ("epicycle.dynamics.simulation", "build_model"),  # after simulate() checked its arguments
        ("epicycle.dynamics.modal", "modes"),
        ("epicycle.diagnosis", "diagnose"),
        ("epicycle.diagnosis.detectability", "detectability"),
        ("epicycle.reproduction.paper", "reproduce_paper"),
        ("epicycle.fleet.runner", "execute"),  # sweep() and fleet_diagnose() check and claim first
        ("epicycle.fleet.store", "collect_table"),
        ("epicycle.fleet", "plot_sweep"),
    ):
        monkeypatch.setattr(importlib.import_module(module), name, computed)
    return tmp_path


# ---------------------------------------------------------------------------- output files
SIM = ["simulate", "-p", "paper", "--duration", "0.05", "--fs", "1000"]
FILE_COMMANDS = {
    "simulate": ([*SIM, "--out"], ".parquet"),
    "simulate-csv": ([*SIM, "--out"], ".csv"),
    "plot": (["plot", "run.parquet", "--out"], ".png"),
    "modes": (["modes", "-p", "paper", "--out"], ".png"),
    "diagnose-md": (["diagnose", "run.parquet", "-p", "paper", "--out"], ".md"),
    "diagnose-png": (["diagnose", "run.parquet", "-p", "paper", "--png"], ".png"),
    "collect": (["sweep", "collect", "sw", "--out"], ".parquet"),
    "sweep-plot": (
        ["sweep", "plot", "sw", "--x", "mesh.sun_stiffness", "--y", "out.sun_speed.rms", "--out"],
        ".png",
    ),
}
BAD_FILES = {
    "existing-folder": lambda ext: "adir",
    "missing-parent": lambda ext: f"nowhere/x{ext}",
    "parent-is-a-file": lambda ext: f"afile.txt/x{ext}",
    "proc": lambda ext: f"/proc/x{ext}",
    "read-only-fs": lambda ext: f"/sys/x{ext}",
    "markup-missing-parent": lambda ext: f"[/]nowhere/[bold]x{ext}",
}


@pytest.mark.parametrize("bad", BAD_FILES)
@pytest.mark.parametrize("command", FILE_COMMANDS)
def test_a_bad_output_file_is_refused_before_computing(capsys, work, command, bad):
    args, ext = FILE_COMMANDS[command]
    path = BAD_FILES[bad](ext)
    line = refused(capsys, work, [*args, path], path)
    assert args[-1] in line  # the option is named


@pytest.mark.parametrize(
    ("args", "path"),
    [
        ([*SIM, "--out"], "r.txt"),
        ([*SIM, "--out"], "r"),
        (["plot", "run.parquet", "--out"], "p.txt"),
        (["plot", "run.parquet", "--out"], "p"),
        (["plot", "run.parquet", "--out"], "p.parquet"),
        (["modes", "-p", "paper", "--out"], "m.csv"),
        (["diagnose", "run.parquet", "-p", "paper", "--png"], "d.md"),
        (["diagnose", "run.parquet", "-p", "paper", "--out"], "d.png"),
        (["sweep", "collect", "sw", "--out"], "t.txt"),
        (["sweep", "collect", "sw", "--out"], "t.json"),
        (["sweep", "plot", "sw", "--x", "mesh.sun_stiffness", "--y", "out.sun_speed.rms", "--out"], "s.csv"),
    ],
)
def test_an_extension_that_does_not_name_the_format_is_refused(capsys, work, args, path):
    line = refused(capsys, work, [*args, path], path)
    assert args[-1] in line


FOLDER_COMMANDS = {
    "sweep": ["sweep", "spec.toml", "--out"],
    "sweep-run": ["sweep", "run", "spec.toml", "--out"],
    "fleet": ["fleet", "diagnose", "fleet.toml", "--out"],
    "study": ["study", "detectability", "--out"],
    "reproduce": ["reproduce", "paper", "--out"],
}
BAD_FOLDERS = ["afile.txt", "afile.txt/sub", "/proc/sub", "/sys/sub", "[/x]afile.txt/[bold]sub"]


@pytest.mark.parametrize("path", BAD_FOLDERS)
@pytest.mark.parametrize("command", FOLDER_COMMANDS)
def test_a_bad_output_folder_is_refused_before_computing(capsys, work, command, path):
    if path.startswith("[/x]"):
        (work / "[/x]afile.txt").parent.mkdir(exist_ok=True)
        (work / "[" / "x]afile.txt").write_text("a file\n", "utf-8")
        path = "[/x]afile.txt/[bold]sub"
    line = refused(capsys, work, [*FOLDER_COMMANDS[command], path], path)
    assert "--out" in line


@pytest.mark.parametrize(
    ("args", "inside", "make"),
    [
        (["study", "detectability", "--out", "o"], "roc.png", "folder"),
        (["study", "detectability", "--out", "o"], "detectability.md", "folder"),
        (["reproduce", "paper", "--out", "o"], "report.md", "folder"),
        (["reproduce", "paper", "--out", "o"], "figure4_motor.png", "folder"),
        (["sweep", "spec.toml", "--out", "o"], "cases", "file"),
        (["sweep", "spec.toml", "--out", "o"], "cases.json", "folder"),
        (["fleet", "diagnose", "fleet.toml", "--out", "o"], "cases", "file"),
        (["fleet", "diagnose", "fleet.toml", "--out", "o"], "cases.json", "folder"),
    ],
)
def test_what_a_folder_command_writes_is_checked_before_computing(capsys, work, args, inside, make):
    (work / "o").mkdir()
    if make == "folder":
        (work / "o" / inside).mkdir()
        (work / "o" / inside / "keep.txt").write_text("kept\n", "utf-8")
    else:
        (work / "o" / inside).write_text("a file\n", "utf-8")
    line = refused(capsys, work, args, inside)
    assert "--out o" in line


LONG = "a" * 300


@pytest.mark.parametrize(
    ("args", "path"),
    [
        ([*SIM, "--out"], LONG + ".parquet"),
        (["plot", "run.parquet", "--out"], LONG + ".png"),
        (["sweep", "collect", "sw", "--out"], LONG + ".csv"),
        (["sweep", "spec.toml", "--out"], LONG),
        (["plot", "run.parquet", "--out"], "fifo.png"),
        (["diagnose", "run.parquet", "-p", "paper", "--out"], "fifo.md"),
    ],
)
def test_a_name_too_long_or_a_pipe_is_refused(capsys, work, args, path):
    os.mkfifo(work / "fifo.png")
    os.mkfifo(work / "fifo.md")
    refused(capsys, work, [*args, path], "--out")


def test_a_name_as_long_as_the_file_system_allows_is_written(tmp_path, results, monkeypatch, capsys):
    shutil.copy(results / "run.parquet", tmp_path / "run.parquet")
    monkeypatch.chdir(tmp_path)
    name = "p" * 251 + ".png"  # 255 bytes: the longest name ext4 and most file systems allow
    assert main(["plot", "run.parquet", "--out", name]) == 0
    assert (tmp_path / name).read_bytes().startswith(b"\x89PNG")
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted([name, "run.parquet"])


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into a read-only folder")
@pytest.mark.parametrize("args", [[*SIM, "--out", "ro/r.parquet"], ["sweep", "spec.toml", "--out", "ro/sw"]])
def test_a_read_only_folder_is_refused(capsys, work, args):
    (work / "ro").mkdir()
    (work / "ro").chmod(0o500)
    try:
        refused(capsys, work, args, "--out")
    finally:
        (work / "ro").chmod(0o700)


# ---------------------------------------------------------------------------- numeric options
@pytest.mark.parametrize(
    ("extra", "needle"),
    [
        (["--start", "5"], "--start"),
        (["--start", "0.05"], "--start"),
        (["--start", "nan"], "--start"),
        (["--start", "-0.01"], "--start"),
        (["--start", "inf"], "--start"),
        (["--duration", "nan"], "--duration"),
        (["--duration", "inf"], "--duration"),
        (["--duration", "0"], "--duration"),
        (["--duration", "-1"], "--duration"),
        (["--fs", "nan"], "--fs"),
        (["--fs", "inf"], "--fs"),
        (["--fs", "0"], "--fs"),
        (["--fs", "-1000"], "--fs"),
    ],
)
def test_simulate_refuses_a_bad_window_before_computing(capsys, work, extra, needle):
    args = ["simulate", "-p", "paper", "--duration", "0.05", "--fs", "1000", "--out", "r.parquet"]
    refused(capsys, work, [*args, *extra], needle)


@pytest.mark.parametrize(
    ("extra", "needle"),
    [
        (["--fmax", "-5"], "--fmax"),
        (["--fmax", "0"], "--fmax"),
        (["--fmax", "nan"], "--fmax"),
        (["--fmax", "inf"], "--fmax"),
        (["--kind", "spectrum", "--fmax", "-5"], "--fmax"),
        (["--start", "nan"], "--start"),
        (["--start", "-1"], "--start"),
        (["--stop", "inf"], "--stop"),
        (["--start", "0.03", "--stop", "0.01"], "--stop"),
        (["--start", "10"], "--start"),
        (["--kind", "bogus"], "--kind"),
        (["--kind", ""], "--kind"),
        (["--channels", "nope"], "nope"),
        (["--channels", ","], "--channels"),
        (["--channels", "[/x]"], "[/x]"),
    ],
)
def test_plot_refuses_nonsense_options(capsys, work, extra, needle):
    refused(capsys, work, ["plot", "run.parquet", "--out", "p.png", *extra], needle)


def test_plot_refuses_a_spectrum_of_two_samples(capsys, work):
    refused(capsys, work, ["plot", "two.parquet", "--kind", "spectrum", "--out", "p.png"], "two.parquet")


@pytest.mark.parametrize(
    ("extra", "needle"),
    [
        (["--snr", "nan"], "--snr"),
        (["--snr", "inf"], "--snr"),
        (["--snr", "-inf"], "--snr"),
        (["--snr", "10,nan"], "--snr"),
        (["--snr", ""], "--snr"),
        (["--snr", "ten"], "--snr"),
        (["--snr", "10,10"], "--snr"),
        (["--realizations", "5"], "--realizations"),
        (["--realizations", "-1"], "--realizations"),
        (["--realizations", "1000000000"], "--realizations"),
        (["--sizes", "1"], "--sizes"),
        (["--sizes", "100000"], "--sizes"),
        (["--sizes", "0"], "--sizes"),
        (["--duration", "nan"], "--duration"),
        (["--duration", "inf"], "--duration"),
        (["--duration", "-1"], "--duration"),
        (["--duration", "0"], "--duration"),
        (["--speed-variation", "nan"], "--speed-variation"),
        (["--speed-variation", "-0.1"], "--speed-variation"),
        (["--speed-variation", "inf"], "--speed-variation"),
        (["--seed", "-1"], "--seed"),
        (["--domain", "bogus"], "--domain"),
        (["--types", ""], "--types"),
        (["--locations", "moon"], "--locations"),
    ],
)
def test_study_refuses_nonsense_options_before_computing(capsys, work, extra, needle):
    refused(capsys, work, ["study", "detectability", "--out", "st", *extra], needle)


@pytest.mark.parametrize(
    "args",
    [
        ["info", "--preset", ""],
        ["config", "show", "--preset", ""],
        ["modes", "--preset", ""],
        ["simulate", "--preset", "", "--out", "r.parquet"],
        ["study", "detectability", "--preset", "", "--out", "st"],
        ["diagnose", "run.parquet", "--preset", "", "--out", "d.md"],
        ["info", "--preset", " "],
    ],
)
def test_an_empty_preset_name_is_refused(capsys, work, args):
    refused(capsys, work, args, "preset")


# ---------------------------------------------------------------------------- markup in user text
@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["info", "[/bold]x.toml"], "[/bold]x.toml"),
        (["info", "[/]x.toml"], "[/]x.toml"),
        (["info", "[bold]x.toml"], "[bold]x.toml"),
        (["info", "--preset", "[/bold]"], "[/bold]"),
        (["info", "--preset", "[red]paper"], "[red]paper"),
        (["plot", "[/x].parquet"], "[/x].parquet"),
        (["info", "-p", "paper", "--set", "[/x]=1"], "[/x]"),
        (["sweep", "status", "[/]nowhere"], "[/]nowhere"),
        (["sweep", "status", "[[records]]"], "[[records]]"),
        (["fleet", "diagnose", "[[records]].toml", "--out", "fl"], "[[records]].toml"),
        (["diagnose", "col.csv", "-p", "paper", "--channels", "[/y]", "--fs", "1000"], "[/x]"),
    ],
)
def test_markup_in_user_text_is_printed_as_is(capsys, work, args, needle):
    (work / "col.csv").write_text("[/x],b\n1,2\n3,4\n", "utf-8")
    refused(capsys, work, args, needle)


def test_markup_in_an_output_name_is_printed_as_is(capsys, tmp_path, results, monkeypatch):
    shutil.copy(results / "run.parquet", tmp_path / "run.parquet")
    (tmp_path / "[").mkdir()
    monkeypatch.chdir(tmp_path)
    name = "[/bold]p[red].png"
    assert main(["plot", "run.parquet", "--out", name]) == 0
    assert f"wrote {name}" in capsys.readouterr().out
    assert (tmp_path / name).read_bytes().startswith(b"\x89PNG")


def test_markup_in_a_folder_and_a_failure_reason_is_printed_as_is(capsys, tmp_path, results, monkeypatch):
    from epicycle.cli.fleet import print_fleet_summary
    from epicycle.fleet import SweepSummary

    (tmp_path / "[").mkdir()
    shutil.copytree(results / "sw", tmp_path / "[" / "x]sw")
    monkeypatch.chdir(tmp_path)
    assert main(["sweep", "status", "[/x]sw"]) == 0
    assert capsys.readouterr().out.startswith("[/x]sw: 1 cases")
    summary = SweepSummary(
        total=2,
        skipped=0,
        done=1,
        failed=1,
        interrupted=False,
        wall_time_s=1.0,
        task_times_s=(0.5,),
        failures=(("c[/]2", "no column '[/y]' in [bold]r.csv"),),
    )
    print_fleet_summary(summary, "sweep [/bold]s.toml")
    printed = capsys.readouterr().out
    assert "sweep [/bold]s.toml: 2 cases" in printed
    assert "failed c[/]2: no column '[/y]' in [bold]r.csv" in printed


def test_the_cli_never_interprets_markup():
    """The consoles print text as given: no call site needs (or may forget) rich's escape()."""
    from epicycle.cli.common import err, out

    assert not out._markup and not err._markup
    cli = Path(__file__).parents[1] / "src" / "epicycle" / "cli"
    for path in cli.glob("*.py"):
        assert "escape(" not in path.read_text("utf-8"), path


# ---------------------------------------------------------------------------- what is written
@pytest.mark.parametrize(
    ("args", "name", "magic"),
    [
        (["plot", "run.parquet", "--out"], "p.jpg", b"\xff\xd8"),
        (["plot", "run.parquet", "--out"], "p.svg", b"<?xml"),
        (["plot", "run.parquet", "--out"], "p.PDF", b"%PDF"),
        (["plot", "run.parquet", "--out"], "p.png", b"\x89PNG"),
    ],
)
def test_a_figure_is_written_in_the_format_its_extension_names(
    tmp_path, results, monkeypatch, args, name, magic
):
    shutil.copy(results / "run.parquet", tmp_path / "run.parquet")
    monkeypatch.chdir(tmp_path)
    assert main([*args, name]) == 0
    assert (tmp_path / name).read_bytes().startswith(magic)


@pytest.mark.parametrize(
    ("args", "umask"),
    [
        (["plot", "run.parquet", "--out", "new.png"], 0o022),
        (["sweep", "collect", "sw", "--out", "new.parquet"], 0o077),
        (["sweep", "collect", "sw", "--out", "new.parquet"], 0o002),
        (["sweep", "collect", "sw", "--out", "new.csv"], 0o027),
    ],
)
def test_a_new_file_follows_the_umask_and_a_replaced_one_keeps_its_mode(
    tmp_path, results, monkeypatch, capsys, umask, args
):
    shutil.copy(results / "run.parquet", tmp_path / "run.parquet")
    shutil.copytree(results / "sw", tmp_path / "sw")
    monkeypatch.chdir(tmp_path)
    new = tmp_path / args[-1]
    old = os.umask(umask)
    try:
        assert main(args) == 0
        assert new.stat().st_mode & 0o777 == 0o666 & ~umask
        new.chmod(0o640)
        assert main(args) == 0
        assert new.stat().st_mode & 0o777 == 0o640
    finally:
        os.umask(old)
    assert not list(tmp_path.rglob(".*.tmp"))


def test_simulate_output_follows_the_umask(tmp_path, monkeypatch):
    from epicycle import load_preset, simulate

    old = os.umask(0o027)
    try:
        path = simulate(load_preset("paper"), 0.002, 1000.0).save(tmp_path / "r.parquet")
        json_path = simulate(load_preset("paper"), 0.002, 1000.0).save(tmp_path / "r.json")
    finally:
        os.umask(old)
    assert path.stat().st_mode & 0o777 == 0o640
    assert json_path.stat().st_mode & 0o777 == 0o640


@pytest.mark.parametrize(
    "args", [["plot", "run.parquet", "--out", "old.png"], ["sweep", "collect", "sw", "--out", "old.png"]]
)
def test_a_failed_write_leaves_the_replaced_file_as_it_was(capsys, tmp_path, results, monkeypatch, args):
    """The disk fills up half-way through writing: the file it would replace keeps its content
    and mode, no temporary file is left, and the error names the file."""
    import matplotlib.figure
    import pandas

    shutil.copy(results / "run.parquet", tmp_path / "run.parquet")
    shutil.copytree(results / "sw", tmp_path / "sw")
    if args[0] == "sweep":
        args = [*args[:-1], "old.parquet"]
    old = tmp_path / args[-1]
    old.write_bytes(b"the previous result")
    old.chmod(0o640)

    def full(self, target, *a, **kw):
        Path(target).write_bytes(b"half a fi")
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", full)
    monkeypatch.setattr(pandas.DataFrame, "to_parquet", full)
    line = refused(capsys, tmp_path, args, old.name)
    assert "space" in line.lower()


def test_a_solver_failure_leaves_an_existing_output_as_it_was(capsys, tmp_path):
    (tmp_path / "r.parquet").write_bytes(b"the previous result")
    args = [*SIM, "--duration", "0.5", "--out", "r.parquet"]
    args += ["--set", "generator.inductance=1e-13", "--set", "solver.max_steps_per_chunk=2000"]
    refused(capsys, tmp_path, args, "integration failed", code=1)
