"""The command line: exit codes, one-line errors, JSON output, config round trip."""

from __future__ import annotations

import json

import pytest

from epicycle.cli.app import main
from epicycle.config import load_config, load_preset


def run(capsys, *args):
    code = main(list(args))
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def test_config_show_loads_back(capsys, tmp_path):
    code, out, _ = run(capsys, "config", "show", "--preset", "nrel-5mw", "--set", "mesh.backlash=1e-5")
    assert code == 0
    path = tmp_path / "c.toml"
    path.write_text(out, "utf-8")
    assert load_config(path) == load_preset("nrel-5mw", {"mesh.backlash": 1e-5})


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (("info", "--preset", "nrel-5mw", "--set", "gear_set.planet_inertia=-1"), "gear_set.planet_inertia"),
        (("info", "--preset", "nrel-5mw", "--set", "gear_set.sun_teeth=0"), "gear_set.sun_teeth"),
        (("info", "--preset", "nrel-5mw", "--set", "mesh.sun_stiffness=nan"), "mesh.sun_stiffness"),
        (("info", "--preset", "nrel-5mw", "--set", "mesh.nonsense=1"), "mesh.nonsense"),
        (("info", "--preset", "nrel-5mw", "--set", 'solver.rtol="x"'), "solver.rtol"),
        (("info", "missing.toml"), "missing.toml"),
        (("info", "--preset", "nope"), "unknown preset"),
        (("simulate", "--preset", "nrel-5mw", "--duration", "-1"), "duration"),
        (("simulate", "--preset", "nrel-5mw", "--duration", "abc"), "duration"),
        (("plot", "missing.parquet"), "missing.parquet"),
        (("info", "--set", "novalue"), "--set: override 'novalue'"),
        (("info", "[/bold]x.toml"), "[/bold]x.toml"),  # markup in user text is printed as is
        (("info", "[bold]x.toml"), "[bold]x.toml"),
        (("simulate", "--preset", "paper", "--duration", "0.05", "--fs", "1000", "--start", "5"), "--start"),
        (("simulate", "--preset", "paper", "--duration", "0.05", "--out", "/no-such-dir/r.parquet"), "exist"),
        (("modes", "-p", "nrel-5mw", "--campbell", "--speed-range", "0:60", "--harmonics", "0"), "--harm"),
        (("study", "detectability", "--out", "/etc/passwd/x"), "is a file, not a folder"),
        (("reproduce", "paper", "--out", "/etc/passwd"), "not a folder"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(capsys, args, needle):
    code, _out, err = run(capsys, *args)
    assert code == 2
    lines = [ln for ln in err.strip().splitlines() if not ln.startswith("warning:")]
    assert len(lines) == 1 and lines[0].startswith("error:")
    assert needle in lines[0]
    assert "Traceback" not in err


def test_solver_failure_is_reported(capsys):
    code, _, err = run(
        capsys,
        "simulate",
        "--preset",
        "paper",
        "--duration",
        "0.5",
        "--set",
        "generator.inductance=1e-13",
        "--set",
        "solver.max_steps_per_chunk=2000",
    )
    assert code == 1
    assert "integration failed" in err and "Traceback" not in err


def test_paper_preset_warns_one_line_per_violation(capsys):
    code, _, err = run(capsys, "info", "--preset", "paper", "--json")
    assert code == 0
    warnings = [ln for ln in err.splitlines() if ln.startswith("warning:")]
    assert len(warnings) == 4


def test_info_json_matches_the_kinematics(capsys):
    code, out, _ = run(capsys, "info", "--preset", "nrel-5mw", "--json")
    data = json.loads(out)
    assert code == 0
    assert data["tooth_ratio"] == pytest.approx(1 + 56 / 19)
    assert data["frequencies_hz"]["mesh"] == pytest.approx(56 * 12.1 / 60, rel=1e-9)
    assert data["rotational_harmonics"] == [3, 6]


def test_simulate_json_and_plot(capsys, tmp_path):
    run_file = tmp_path / "run.parquet"
    code, out, _ = run(
        capsys,
        "simulate",
        "--preset",
        "nrel-5mw",
        "--duration",
        "0.2",
        "--fs",
        "2000",
        "--out",
        str(run_file),
        "--json",
    )
    assert code == 0
    data = json.loads(out)
    assert abs(data["energy_residual"]) < 1e-6
    assert data["solver"]["steps"] > 0
    assert set(data["channels"]["sun_speed"]) == {"mean", "rms", "peak_to_peak"}
    for kind in ("time", "spectrum"):
        png = tmp_path / f"{kind}.png"
        code, _, err = run(
            capsys,
            "plot",
            str(run_file),
            "--channels",
            "sun_speed,generator_current",
            "--kind",
            kind,
            "--out",
            str(png),
        )
        assert code == 0, err
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    code, _, err = run(capsys, "plot", str(run_file), "--channels", "nope", "--out", str(png))
    assert code == 2 and "nope" in err


def test_simulate_table_output(capsys):
    code, out, _ = run(capsys, "simulate", "--preset", "paper-literal", "--duration", "0.2", "--fs", "2000")
    assert code == 0
    assert "paper_literal (not physically consistent)" in out
    assert "motor_current" in out and "residual" in out


def test_the_cli_restores_the_process_warning_and_logging_setup(capsys):
    """A notebook or a program calling main() keeps its own warning display and logging."""
    import logging
    import warnings

    before = (warnings.showwarning, logging.getLogger("epicycle").handlers[:], warnings.filters[:])
    run(capsys, "info", "--preset", "paper")
    after = (warnings.showwarning, logging.getLogger("epicycle").handlers[:], warnings.filters[:])
    assert after == before


def test_the_command_list_has_one_sentence_per_command(capsys):
    """``epicycle --help`` lists each command with its docstring's first sentence, not cut at the
    docstring's own line breaks (before: "runs of more than" ended simulate's line)."""
    assert main(["--help"]) == 0
    text = " ".join(capsys.readouterr().out.replace("│", " ").split())  # the box unwrapped
    assert "runs of more than 500 000 samples are streamed to disk in bounded memory)." in text
    assert "A planar configuration" not in text  # the second sentence is the command's own help
