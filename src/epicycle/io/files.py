"""Writing results safely: check a target first, write a temporary file, rename it into place
(an interrupted write never leaves a half-written file behind); tables with a metadata line."""

from __future__ import annotations

import os
import secrets
from collections.abc import Callable
from contextlib import suppress
from pathlib import Path

import numpy as np

from epicycle.errors import DataError


def check_writable(path: str | Path) -> Path:
    """Raise :class:`DataError` unless a file can be written at ``path``: its folder exists and is
    writable, and ``path`` is not a folder. Call it before a long computation whose result goes
    there."""
    path = Path(path)
    folder = path.parent if str(path.parent) else Path(".")
    if path.is_dir():
        raise DataError(f"{path}: is a folder, not a file name", parameter="path")
    if not folder.is_dir():
        raise DataError(f"{path}: folder {folder} does not exist", parameter="path")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise DataError(f"{path}: folder {folder} is not writable", parameter="path")
    return path


def atomic_write(path: str | Path, write: Callable[[Path], None]) -> Path:
    """Call ``write(tmp_path)`` and rename the temporary file to ``path`` when it succeeded.

    Raises
    ------
    DataError
        When the file cannot be created or replaced (naming it); nothing is left behind.
    """
    path = check_writable(path)
    try:  # created like open() would: the umask (and a folder's default ACL) set its mode
        tmp = path.with_name(f".{path.name}.{secrets.token_hex(6)}.tmp")
        os.close(os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666))
    except OSError as err:
        raise DataError(f"{path}: cannot be written: {err.strerror}", parameter="path") from None
    try:
        write(tmp)
        with suppress(OSError):  # no such file yet, or a file system without modes
            os.chmod(tmp, path.stat().st_mode & 0o777)  # a replaced file keeps its mode
        os.replace(tmp, path)
    except OSError as err:
        with suppress(OSError):
            os.unlink(tmp)
        raise DataError(f"{path}: cannot be written: {err.strerror or err}", parameter="path") from None
    except BaseException:
        with suppress(OSError):
            os.unlink(tmp)
        raise
    return path


def write_table_with_metadata(path: str | Path, columns: dict[str, np.ndarray], metadata: str) -> Path:
    """Write equal-length float columns to ``.parquet`` (metadata in the schema, key ``epicycle``)
    or ``.csv`` (metadata on a first line ``# epicycle …``), atomically; float64, lossless."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix == ".parquet":
        import pyarrow as pa
        import pyarrow.parquet as pq

        # arrays from the float64 buffers themselves: zero-copy, and pa.table() would import
        # pandas (0.35 s) only to check whether it was given a DataFrame
        arrays = []
        for values in columns.values():
            v = np.ascontiguousarray(values, dtype=np.float64)
            arrays.append(pa.Array.from_buffers(pa.float64(), v.size, [None, pa.py_buffer(v)]))
        table = pa.Table.from_arrays(arrays, names=list(columns))
        table = table.replace_schema_metadata({b"epicycle": metadata.encode()})
        # no dictionary encoding: float channels have few repeated values, and trying costs 7×
        return atomic_write(path, lambda tmp: pq.write_table(table, tmp, use_dictionary=False))
    if suffix == ".csv":
        import pandas as pd

        def write_csv(tmp: Path) -> None:
            with open(tmp, "w", encoding="utf-8", newline="") as fh:
                fh.write("# epicycle " + metadata + "\n")
                pd.DataFrame(dict(columns)).to_csv(fh, index=False, float_format="%.17g")

        return atomic_write(path, write_csv)
    raise DataError(f"{path}: unsupported output type {suffix!r} (use .parquet, .csv or .json)")


def read_table_with_metadata(path: str | Path) -> tuple[dict[str, np.ndarray], str]:
    """Read a file written by :func:`write_table_with_metadata`: its float columns and metadata."""
    path = Path(path)
    if not path.exists():
        raise DataError(f"{path}: file not found")
    if path.is_dir():  # pyarrow would read a folder as a (partitioned) dataset
        raise DataError(f"{path}: is a folder, not a result file")
    suffix = path.suffix.lower()
    try:
        if suffix == ".parquet":
            import pyarrow.parquet as pq

            table = pq.read_table(path)
            raw = (table.schema.metadata or {}).get(b"epicycle")
            if raw is None:
                raise DataError(f"{path}: not an epicycle result (no epicycle metadata)")
            cols = {name: table.column(name).to_numpy() for name in table.column_names}
            text = raw.decode()
        elif suffix == ".csv":
            import pandas as pd

            with open(path, encoding="utf-8") as fh:
                first = fh.readline()
                if not first.startswith("# epicycle "):
                    raise DataError(f"{path}: not an epicycle result (no metadata line)")
                text = first[len("# epicycle ") :]
                frame = pd.read_csv(fh)
            cols = {name: frame[name].to_numpy(dtype=float) for name in frame.columns}
        else:
            raise DataError(f"{path}: unsupported file type {suffix!r}")
    except DataError:
        raise
    except Exception as err:
        raise DataError(f"{path}: cannot be read: {err}") from None
    return {k: np.ascontiguousarray(v, dtype=float) for k, v in cols.items()}, text
