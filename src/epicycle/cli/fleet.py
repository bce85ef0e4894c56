"""Commands on many cases: sweep run/status/collect/plot, fleet diagnose."""

from __future__ import annotations

import json
import sys
from dataclasses import replace
from pathlib import Path
from typing import Annotated

import numpy as np
import typer
from rich.table import Table

from epicycle.cli.common import (
    JsonOpt,
    SchedulerOpt,
    WorkersOpt,
    err,
    fleet_progress,
    out,
    output_file,
    output_folder,
)


def print_fleet_summary(summary, what: str) -> None:
    t = Table(title=f"{what}: {summary.total} cases")
    for col in ("already done", "ran ok", "failed", "remaining", "wall time", "median task"):
        t.add_column(col, justify="right")
    med = f"{np.median(summary.task_times_s):.3g} s" if summary.task_times_s else "—"
    t.add_row(
        str(summary.skipped),
        str(summary.done),
        str(summary.failed),
        str(summary.remaining),
        f"{summary.wall_time_s:.1f} s",
        med,
    )
    out.print(t)
    for case_id, reason in summary.failures[:10]:
        out.print(f"failed {case_id}: {reason}")


def exit_if_interrupted(summary) -> None:
    """After the summary of an interrupted run (Ctrl-C): one line and exit status 130."""
    if summary.interrupted:
        err.print(
            f"error: interrupted: {summary.remaining} of {summary.total} cases remain; "
            "re-run the same command to finish them"
        )
        raise typer.Exit(130)


def _options(workers: int, **kw):
    """The run options; ``--workers`` and ``--scheduler`` are checked here (RunOptions names them),
    before any input is read."""
    from epicycle.fleet import RunOptions

    return RunOptions(workers=workers, **kw)


def sweep_run(
    spec: Annotated[Path, typer.Argument(help="sweep spec TOML")],
    out_dir: Annotated[Path, typer.Option("--out", "-o", help="output folder")] = Path("out/sweep"),
    scheduler: SchedulerOpt = None,
    workers: WorkersOpt = 2,
    retry_failed: Annotated[bool, typer.Option("--retry-failed", help="run failed cases again")] = False,
    as_json: JsonOpt = False,
) -> None:
    """Run or resume a sweep (also: epicycle sweep SPEC.toml --out DIR)."""
    from epicycle.fleet import cases, load_spec, sweep
    from epicycle.fleet.store import FOLDER_DIRS, FOLDER_FILES

    output_folder(out_dir, files=FOLDER_FILES, folders=FOLDER_DIRS)
    options = _options(workers, scheduler=scheduler, retry_failed=retry_failed)
    sp, base = load_spec(spec)  # fails before any case starts
    cb, close = fleet_progress(not as_json and err.is_terminal, len(cases(sp, base)))
    try:
        summary = sweep(spec, out_dir, replace(options, progress=cb))
    finally:
        close()
    if as_json:
        sys.stdout.write(summary.to_json() + "\n")
    else:
        print_fleet_summary(summary, f"sweep {spec}")
    exit_if_interrupted(summary)


def sweep_status(
    out_dir: Annotated[Path, typer.Argument(help="sweep folder")], as_json: JsonOpt = False
) -> None:
    """Counts of a sweep folder: total, ok, failed, remaining."""
    from epicycle.fleet import status

    st = status(out_dir)
    if as_json:
        sys.stdout.write(json.dumps(st) + "\n")
        return
    out.print(
        f"{out_dir}: {st['total']} cases — {st['ok']} ok, {st['failed']} failed, {st['remaining']} remaining"
    )


def sweep_collect(
    out_dir: Annotated[Path, typer.Argument(help="sweep or fleet folder")],
    table: Annotated[Path, typer.Option("--out", "-o", help="table file (.parquet or .csv)")] = Path(
        "table.parquet"
    ),
) -> None:
    """Gather the finished rows into one table."""
    from epicycle.fleet import collect
    from epicycle.io import TABLE_SUFFIXES

    output_file(table, "--out", TABLE_SUFFIXES)
    out.print(f"wrote {collect(out_dir, table)}")


def sweep_plot(
    out_dir: Annotated[Path, typer.Argument(help="sweep folder")],
    x: Annotated[str, typer.Option(help="swept field on the x axis")],
    y: Annotated[str, typer.Option(help="output column, e.g. out.generator_current.rms")],
    by: Annotated[str | None, typer.Option(help="swept field: one line per value")] = None,
    png: Annotated[
        Path, typer.Option("--out", "-o", help="figure file: .png, .svg, .pdf or .jpg")
    ] = Path("sweep.png"),
) -> None:
    """An indicator against a swept parameter, one line per value of another axis."""
    from epicycle.errors import DataError
    from epicycle.fleet import plot_sweep
    from epicycle.io import FIGURE_FORMATS
    from epicycle.plotting import save_figure

    output_file(png, "--out", FIGURE_FORMATS)
    try:
        fig = plot_sweep(out_dir, x, y, by)
    except DataError as e:  # "x = 'name': ..." names the parameter: name the flag
        msg = str(e)
        raise DataError(
            f"--{msg.replace(' = ', ' ', 1)}" if msg.startswith(("x =", "y =", "by =")) else msg
        ) from None
    save_figure(fig, png, dpi=110)
    out.print(f"wrote {png}")


def fleet_diagnose_cmd(
    manifest: Annotated[Path, typer.Argument(help="manifest TOML of records and configurations")],
    out_dir: Annotated[Path, typer.Option("--out", "-o", help="output folder")] = Path("out/fleet"),
    scheduler: SchedulerOpt = None,
    workers: WorkersOpt = 2,
    retry_failed: Annotated[
        bool, typer.Option("--retry-failed", help="diagnose failed records again")
    ] = False,
) -> None:
    """Diagnose many measured records on the cluster, resumably."""
    from epicycle.fleet import fleet_diagnose
    from epicycle.fleet.store import FOLDER_DIRS, FOLDER_FILES

    output_folder(out_dir, files=FOLDER_FILES, folders=FOLDER_DIRS)
    options = _options(workers, scheduler=scheduler, retry_failed=retry_failed)
    summary = fleet_diagnose(manifest, out_dir, options)
    print_fleet_summary(summary, f"fleet {manifest}")
    exit_if_interrupted(summary)
