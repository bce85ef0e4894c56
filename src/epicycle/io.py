"""Reading input data files and writing results safely.

Data files are read with pandas/pyarrow only (never pickle or eval). Every problem is reported as a
:class:`~epicycle.errors.DataError` that names the file, the column and, where it applies, the row.
Results are written to a temporary file in the target folder and renamed into place, so an
interrupted write never leaves a half-written file behind.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Callable
from contextlib import suppress
from pathlib import Path

import numpy as np

from .errors import DataError


def atomic_write(path: str | Path, write: Callable[[Path], None]) -> Path:
    """Call ``write(tmp_path)`` and rename the temporary file to ``path`` when it succeeded."""
    path = Path(path)
    if path.parent and not path.parent.exists():
        raise DataError(f"{path}: folder {path.parent} does not exist")
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent or ".")
    os.close(fd)
    try:
        write(Path(tmp))
        os.replace(tmp, path)
    except BaseException:
        with suppress(OSError):
            os.unlink(tmp)
        raise
    return path


def read_table(path: str | Path, columns: list[str] | None = None):
    """Read a CSV or Parquet table into a pandas DataFrame, checking the requested columns.

    Parameters
    ----------
    path : str or Path
        ``.csv`` or ``.parquet`` file.
    columns : list of str, optional
        Columns that must exist and be numeric, finite and complete.
    """
    import pandas as pd

    path = Path(path)
    if not path.exists():
        raise DataError(f"{path}: file not found")
    suffix = path.suffix.lower()
    try:
        if suffix == ".parquet":
            frame = pd.read_parquet(path)
        elif suffix in (".csv", ".txt"):
            frame = pd.read_csv(path, comment=None)
        else:
            raise DataError(f"{path}: unsupported file type {suffix!r} (use .csv or .parquet)")
    except DataError:
        raise
    except Exception as err:  # pandas/pyarrow raise many types for a malformed file
        raise DataError(f"{path}: cannot be read as {suffix[1:]}: {err}") from None
    for col in columns or []:
        if col not in frame.columns:
            raise DataError(f"{path}: missing column {col!r} (columns: {', '.join(map(str, frame.columns))})")
        values = pd.to_numeric(frame[col], errors="coerce")
        bad = np.flatnonzero(~np.isfinite(values.to_numpy(dtype=float)))
        if bad.size:
            row = int(bad[0])
            raise DataError(
                f"{path}: column {col!r}, row {row + 1}: not a finite number ({frame[col].iloc[row]!r})"
            )
        frame[col] = values.astype(float)
    return frame


def read_torque_series(path: str | Path) -> tuple[np.ndarray, np.ndarray]:
    """Read a prescribed input torque: columns ``time`` (s, strictly increasing) and ``torque`` (N·m).

    Between samples the torque is interpolated linearly; outside the record it is held constant.
    """
    frame = read_table(path, ["time", "torque"])
    t = frame["time"].to_numpy(dtype=float)
    v = frame["torque"].to_numpy(dtype=float)
    if t.size < 2:
        raise DataError(f"{path}: at least 2 rows are needed (found {t.size})")
    steps = np.diff(t)
    if np.any(steps <= 0):
        row = int(np.flatnonzero(steps <= 0)[0]) + 2
        raise DataError(f"{path}: column 'time', row {row}: time must increase strictly")
    return np.ascontiguousarray(t), np.ascontiguousarray(v)


def read_profile(
    path: str | Path, x_column: str, value_column: str, domain: str
) -> tuple[np.ndarray, np.ndarray]:
    """A measured error profile: ``x_column`` (degrees of the gear, or seconds) and ``value_column``.

    Angle profiles cover one revolution (values outside [0, 360) wrap, duplicates are an error);
    time profiles must increase strictly. At least 4 rows.
    """
    frame = read_table(path, [x_column, value_column])
    x = frame[x_column].to_numpy(dtype=float)
    v = frame[value_column].to_numpy(dtype=float)
    if x.size < 4:
        raise DataError(f"{path}: a profile needs at least 4 rows (found {x.size})")
    if domain == "time":
        steps = np.diff(x)
        if np.any(steps <= 0):
            row = int(np.flatnonzero(steps <= 0)[0]) + 2
            raise DataError(f"{path}: column {x_column!r}, row {row}: time must increase strictly")
    else:
        wrapped = np.mod(x, 360.0)
        if np.unique(np.round(wrapped, 12)).size != x.size:
            raise DataError(f"{path}: column {x_column!r}: repeated angles within one revolution")
    return np.ascontiguousarray(x), np.ascontiguousarray(v)
