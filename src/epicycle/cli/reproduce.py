"""Reproduce published experiments: the founding paper."""

from __future__ import annotations

import sys
import time
from pathlib import Path
from typing import Annotated

import typer
from rich.table import Table

from epicycle.cli.common import (
    JsonOpt,
    SetOpt,
    err,
    fmt,
    out,
    output_folder,
)
from epicycle.results import dumps


def _print_paper_table(rep) -> None:
    t = Table(title="Founding paper, Table 2 — case 1: no error | case 2: e1 = 0.0018 m on planet 1")
    t.add_column("figure")
    t.add_column("unit")
    for head in ("paper 1", "paper 2", "literal 1", "literal 2", "consistent 1", "consistent 2"):
        t.add_column(head, justify="right")
    for r in rep.rows:
        cells = [fmt(r.paper[0]), fmt(r.paper[1])]
        for mode in ("literal", "consistent"):
            for case in (1, 2):
                cells.append(f"{fmt(getattr(r, mode)[case - 1])} ({r.deviation(mode, case):+.1f}%)")
        t.add_row(r.name, r.unit, *cells)
    resid = [f"{rep.energy(m, c).relative_residual:.1e}" for m in ("paper-literal", "paper") for c in (1, 2)]
    t.add_row("energy residual / input", "—", "", "", *resid)
    out.print(t)
    out.print(f"statistic: {rep.statistic}")
    out.print(f"THD convention: {rep.thd_convention}")
    out.print(
        "literal = the paper's equations as printed (NOT energy-consistent: its residual is "
        "energy the generator creates); consistent = epicycle's model. In brackets: deviation "
        "from the paper."
    )


def reproduce_paper_cmd(
    out_dir: Annotated[Path | None, typer.Option("--out", "-o", help="folder for report.md, figures")] = None,
    fs: Annotated[float, typer.Option(help="sample rate of the runs, Hz")] = 10_000.0,
    set_: SetOpt = None,
    as_json: JsonOpt = False,
) -> None:
    """Table 2 and Figures 4–5 of the founding paper, literal and consistent, with a report."""
    from epicycle.config import parse_override
    from epicycle.errors import ResourceError
    from epicycle.reproduction.paper import PaperReproduction, reproduce_paper

    output_folder(out_dir, files=PaperReproduction.REPORT_FILES)
    sets = dict(parse_override(s) for s in set_ or [])
    t0 = time.perf_counter()
    status = None if as_json or not err.is_terminal else err.status("running the paper's cases")
    if status:
        status.start()
    try:
        rep = reproduce_paper(
            fs=fs,
            overrides=sets or None,
            progress=(lambda s: status.update(f"running {s}")) if status else None,
        )
    except ResourceError as e:  # the runs' durations are the paper's: --fs is what sets their size
        raise ResourceError(str(e), parameter="fs") from None
    finally:
        if status:
            status.stop()
    paths = rep.write_report(out_dir) if out_dir is not None else {}
    if as_json:
        data = rep.as_dict()
        data["files"] = {k: str(v) for k, v in paths.items()}
        sys.stdout.write(dumps(data) + "\n")
        return
    _print_paper_table(rep)
    if paths:
        out.print(f"wrote {paths['report']} with {len(paths) - 2} figures and {paths['json'].name}")
    out.print(f"({time.perf_counter() - t0:.1f} s)")


