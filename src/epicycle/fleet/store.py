"""The output folder of a sweep or a fleet diagnosis: rows on disk, status, collection.

Layout: ``spec.toml`` (a sweep's spec), ``cases.json`` (every case's id and parameters, in case
order), ``cases/status=ok|failed/<id>.parquet`` (one row per finished case: a hive-partitioned
Parquet dataset whose partition is the status), ``signals/<id>.parquet`` (full signals, when
recorded). Every file is written to a temporary name and renamed into place, so a reader never sees
half a row; which cases are finished is known from the file names alone.

Nothing here needs dask: workers call :func:`write_row`, the driver the rest.
"""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any

from epicycle.errors import ConfigError, DataError
from epicycle.fleet.checks import load_cases
from epicycle.io import atomic_write
from epicycle.version import __version__

STATUSES = ("ok", "failed")
#: The files and sub-folders of an output folder (see the module docstring).
FOLDER_FILES = ("spec.toml", "cases.json")
FOLDER_DIRS = ("cases", "signals")

#: A temporary file older than this (s) has no writer left (a row is written within seconds).
STALE_TEMPORARY_S = 300.0


def row_path(out_dir: Path, case_id: str, status: str) -> Path:
    """Where a case's row lives: ``cases/status=<status>/<id>.parquet``."""
    return Path(out_dir) / "cases" / f"status={status}" / f"{case_id}.parquet"


def base_row(task: dict[str, Any]) -> dict[str, Any]:
    """The identifying columns of a task's row (status ``ok`` until something fails)."""
    row: dict[str, Any] = {"case_id": task["id"], "status": "ok", "reason": ""}
    if "file" in task:
        row["file"] = task["file"]
    row.update({f"param.{k}": v for k, v in task.get("params", {}).items()})
    row.update({"config_hash": task["id"], "version": __version__})
    if "seed" in task:
        row["seed"] = task["seed"]
    return row


def short(row: dict[str, Any]) -> dict[str, Any]:
    """What a task returns to the client: the status, never the outputs."""
    return {k: row[k] for k in ("case_id", "status", "reason", "wall_time_s")}


def write_row(out_dir: Path, row: dict[str, Any]) -> None:
    """Write a case's row atomically into its status partition; an ``ok`` row replaces the case's
    ``failed`` row (a retry that succeeded)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    row = dict(row)
    status = row.pop("status")
    if status not in STATUSES:
        raise DataError(f"row {row.get('case_id')!r}: status must be one of {STATUSES} (got {status!r})")
    path = row_path(out_dir, row["case_id"], status)
    path.parent.mkdir(parents=True, exist_ok=True)
    table = pa.table({k: [v] for k, v in row.items()})
    atomic_write(path, lambda tmp: pq.write_table(table, tmp))
    if status == "ok":
        row_path(out_dir, row["case_id"], "failed").unlink(missing_ok=True)


def case_ids(out_dir: Path) -> dict[str, set[str]]:
    """The case ids with a row, per status (a directory listing: no file is opened). A case with
    both rows (a retry that succeeded before its failed row was removed) counts as ``ok``."""
    ids = {
        st: {f.stem for f in (Path(out_dir) / "cases" / f"status={st}").glob("*.parquet")} for st in STATUSES
    }
    ids["failed"] -= ids["ok"]
    return ids


def row_stamps(out_dir: Path, ids: set[str], status: str) -> dict[str, tuple[int, int]]:
    """The (inode, modification time in ns) of the rows of the cases ``ids`` that have one in the
    ``status`` partition: a row written again since (a renamed temporary file) has another."""
    stamps = {}
    for case_id in ids:
        try:
            st = row_path(out_dir, case_id, status).stat()
        except FileNotFoundError:
            continue
        stamps[case_id] = (st.st_ino, st.st_mtime_ns)
    return stamps


def finished(out_dir: Path, retry_failed: bool = False) -> set[str]:
    """The cases a run skips: those with a row (only the ``ok`` ones when retrying failures)."""
    ids = case_ids(out_dir)
    return ids["ok"] if retry_failed else ids["ok"] | ids["failed"]


def recorded(out_dir: Path, case_id: str) -> dict[str, Any] | None:
    """The short status (:func:`short`) of a case's row on disk, or None when it has none."""
    import pyarrow.parquet as pq

    for st in ("ok", "failed"):
        path = row_path(out_dir, case_id, st)
        if path.exists():
            row = pq.read_table(path, columns=["reason", "wall_time_s"]).to_pylist()[0]
            return {"case_id": case_id, "status": st, **row}
    return None


def remove_stale_temporaries(
    out_dir: Path, max_age_s: float = STALE_TEMPORARY_S, now: float | None = None
) -> int:
    """Delete the temporary files a killed writer left (``atomic_write``'s ``.NAME.*.tmp``) that
    are older than ``max_age_s``; younger ones may belong to tasks of an interrupted client that
    are still finishing. Returns how many were deleted."""
    now = time.time() if now is None else now
    n = 0
    for folder in (Path(out_dir) / "cases", Path(out_dir) / "signals"):
        for f in folder.rglob(".*.tmp"):
            if now - f.stat().st_mtime > max_age_s:
                f.unlink(missing_ok=True)
                n += 1
    return n


def write_cases(out_dir: Path, entries: list[dict[str, Any]]) -> None:
    """Write ``cases.json``: every case's ``{"id", "params"}``, in case order."""
    text = json.dumps(entries, indent=1)
    Path(out_dir).mkdir(parents=True, exist_ok=True)
    atomic_write(Path(out_dir) / "cases.json", lambda tmp: tmp.write_text(text, "utf-8"))


def claim(out_dir: Path, spec_text: str) -> None:
    """Make ``out_dir`` the folder of the sweep whose spec is ``spec_text`` (written to
    ``spec.toml``); a folder holding rows of a different spec is refused."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    prior = out / "spec.toml"
    if prior.exists() and prior.read_text("utf-8") != spec_text and any((out / "cases").rglob("*.parquet")):
        raise ConfigError(f"{out}: holds a different sweep (spec.toml differs); use another output folder")
    atomic_write(prior, lambda tmp: tmp.write_text(spec_text, "utf-8"))


def status(out_dir: str | Path) -> dict[str, int]:
    """Counts of a sweep folder: total cases, finished ok, failed, remaining (from the file
    names alone, so instant for any number of cases)."""
    out = Path(out_dir)
    cases = load_cases(out)
    if cases is None:
        raise DataError(f"{out}: not a sweep folder (no cases.json)")
    total = len(cases)
    ids = case_ids(out)
    ok, failed = len(ids["ok"]), len(ids["failed"])
    return {"total": total, "ok": ok, "failed": failed, "remaining": total - ok - failed}


def collect_table(out_dir: str | Path):
    """All finished rows of a sweep or fleet folder as one pandas DataFrame, in case order.

    The row files need not share columns (a failed case has no outputs); they are read under the
    union of their schemas, missing values as nulls."""
    import pyarrow as pa
    import pyarrow.dataset as ds
    import pyarrow.parquet as pq

    out = Path(out_dir)
    order = load_cases(out)  # None for a folder without cases.json
    ids = case_ids(out)
    files = [str(row_path(out, i, st)) for st in STATUSES for i in sorted(ids[st])]
    if not files:
        raise DataError(f"{out}: no finished cases")
    try:
        schema = pa.unify_schemas([pq.read_schema(f) for f in files], promote_options="permissive")
        schema = schema.append(pa.field("status", pa.string()))
        data = ds.dataset(
            files, schema=schema, format="parquet", partitioning="hive", partition_base_dir=str(out / "cases")
        )
        frame = data.to_table().to_pandas()
    except (pa.ArrowException, OSError) as err:
        raise DataError(f"{out}: cannot read the case rows: {err}") from None
    if order is not None:
        rank = {c.id: i for i, c in enumerate(order)}
        frame = (
            frame.assign(_o=frame["case_id"].map(rank)).sort_values("_o", kind="stable").drop(columns="_o")
        )
    cols = ["case_id", "status", *[c for c in frame.columns if c not in ("case_id", "status")]]
    return frame[cols].reset_index(drop=True)


def collect(out_dir: str | Path, path: str | Path) -> Path:
    """Write the finished rows to one ``.parquet`` or ``.csv`` table, atomically (any other
    extension is refused before anything is read)."""
    path = Path(path)
    if path.suffix.lower() not in (".parquet", ".csv"):
        got = path.suffix or "no extension"
        raise DataError(f"{path}: a table is written as .parquet or .csv (got {got!r})")
    frame = collect_table(out_dir)
    if path.suffix.lower() == ".csv":
        return atomic_write(path, lambda tmp: frame.to_csv(tmp, index=False))
    return atomic_write(path, lambda tmp: frame.to_parquet(tmp, index=False))
