"""Writing results safely: check a target first, write a temporary file, rename it into place
(an interrupted write never leaves a half-written file behind); tables with a metadata line."""

from __future__ import annotations

import math
import os
import secrets
from collections.abc import Callable
from contextlib import suppress
from pathlib import Path

import numpy as np

from epicycle.errors import DataError

#: The table formats :func:`~epicycle.io.write_table_with_metadata` writes, by file extension.
TABLE_SUFFIXES = (".parquet", ".csv")
#: The figure formats :func:`epicycle.plotting.save_figure` writes: file extension to the format
#: name matplotlib knows (a matplotlib dependency, Pillow, writes JPEG).
FIGURE_FORMATS = {".png": "png", ".svg": "svg", ".pdf": "pdf", ".jpg": "jpeg", ".jpeg": "jpeg"}


def _temporary(path: Path) -> Path:
    """A fresh temporary name next to ``path`` (``.NAME.XXXX.tmp``, short enough for any name)."""
    return path.with_name(f".{path.name[:200]}.{secrets.token_hex(6)}.tmp")


def _probe(folder: Path, name: str = "epicycle-probe") -> str | None:
    """Create and delete an empty temporary file in ``folder``: None if that worked, else the
    reason (the only reliable test: permission bits say nothing of read-only or pseudo file
    systems, ACLs or root)."""
    probe = _temporary(folder / name)
    try:
        os.close(os.open(probe, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600))
    except OSError as err:
        return err.strerror or str(err)
    with suppress(OSError):
        os.unlink(probe)
    return None


def _check_target(path: Path) -> None:
    folder = path.parent
    if path.is_dir():
        raise DataError(f"{path}: is a folder, not a file name", parameter="path")
    if path.exists() and not path.is_file():
        raise DataError(f"{path}: exists and is not a regular file", parameter="path")
    if not folder.exists():
        raise DataError(f"{path}: folder {folder} does not exist", parameter="path")
    if not folder.is_dir():
        raise DataError(f"{path}: {folder} is a file, not a folder", parameter="path")


def _name_max(folder: Path) -> int:
    try:
        return os.pathconf(folder, "PC_NAME_MAX")
    except (OSError, ValueError):  # pragma: no cover - a platform without pathconf
        return 255


def check_writable(path: str | Path, suffixes: tuple[str, ...] | None = None) -> Path:
    """Raise :class:`DataError` unless a file can be written at ``path``: not a folder (nor a
    device or pipe), its extension one of ``suffixes`` (lower case, e.g. ``(".png", ".svg")``; any
    when None), its folder exists and a file can be created there (tried). Call it before a long
    computation whose result goes there; it leaves nothing behind.

    Examples
    --------
    >>> check_writable("/no-such-folder/run.parquet")
    Traceback (most recent call last):
    ...
    epicycle.errors.DataError: /no-such-folder/run.parquet: folder /no-such-folder does not exist
    """
    path = Path(path)
    try:
        if path.is_dir():
            raise DataError(f"{path}: is a folder, not a file name", parameter="path")
        if suffixes is not None and path.suffix.lower() not in suffixes:
            what = f"cannot write a {path.suffix!r} file" if path.suffix else "no extension names the format"
            raise DataError(f"{path}: {what} (use {', '.join(suffixes)})", parameter="path")
        _check_target(path)
        if len(os.fsencode(path.name)) > _name_max(path.parent):
            raise DataError(f"{path}: file name too long", parameter="path")
    except OSError as err:  # a name the file system refuses to look up (too long, a loop)
        raise DataError(f"{path}: {err.strerror or err}", parameter="path") from None
    reason = _probe(path.parent, path.name)
    if reason is not None:
        raise DataError(f"{path}: folder {path.parent} is not writable: {reason}", parameter="path")
    return path


def check_writable_folder(
    folder: str | Path, files: tuple[str, ...] = (), folders: tuple[str, ...] = ()
) -> Path:
    """Raise :class:`DataError` unless ``folder`` is, or can be created as, a folder that files can
    be written into (tried in it, or in its nearest existing parent), in which the ``files`` to be
    written are not folders and the sub-``folders`` to be made are not files; it leaves nothing
    behind."""
    folder = Path(folder)
    try:
        existing = folder
        while not existing.exists() and existing != existing.parent:
            existing = existing.parent
    except OSError as err:  # a name the file system refuses to look up (too long, a loop)
        raise DataError(f"{folder}: {err.strerror or err}", parameter="path") from None
    if existing == folder and not folder.is_dir():
        raise DataError(f"{folder}: exists and is not a folder", parameter="path")
    if not existing.is_dir():
        raise DataError(f"{folder}: cannot be created ({existing} is a file, not a folder)", parameter="path")
    reason = _probe(existing)
    if reason is not None:
        where = "" if existing == folder else f" ({existing} is not writable)"
        raise DataError(f"{folder}: cannot be written{where}: {reason}", parameter="path")
    for name in files:
        if (folder / name).exists() and not (folder / name).is_file():
            raise DataError(f"{folder}: {name} in it is not a file it can replace", parameter="path")
    for name in folders:
        if (folder / name).exists() and not (folder / name).is_dir():
            raise DataError(f"{folder}: {name} in it is a file, not a folder", parameter="path")
    return folder


def atomic_write(path: str | Path, write: Callable[[Path], None]) -> Path:
    """Call ``write(tmp_path)`` and rename the temporary file to ``path`` when it succeeded.

    The temporary file is created in ``path``'s folder like :func:`open` creates a file (mode
    ``0o666`` less the umask); a file that is replaced keeps its mode.

    Raises
    ------
    DataError
        When the file cannot be created or replaced (naming it); nothing is left behind, and a
        file that was there is left as it was.
    """
    path = Path(path)
    _check_target(path)
    tmp = _temporary(path)
    try:
        os.close(os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666))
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


def check_parquet_load(path: str | Path, instead: str) -> None:
    """Refuse to load a result file whose columns would exceed the memory ceiling
    (:func:`check_load`); the advice reads it a row group at a time, then ``instead``."""
    advice = f"read it a row group at a time (pyarrow.parquet.ParquetFile(path).iter_batches) {instead}"
    check_load(path, None, advice)


def load_estimate(path: str | Path, only: set[str] | None = None) -> tuple[float, str]:
    r"""The memory a read of ``path`` (:func:`read_recording`, the columns ``only`` of a Parquet
    file) takes, bytes, and what it loads, from the file's size and its first lines or its
    metadata, without reading it: 16 B a value (the values and the table they come from) for CSV
    and Parquet, twice the arrays a MAT file lists, twice the file for TDMS, five times it for
    JSON (Python lists of floats); 0 for what the readers do not read (they say why).

    Examples
    --------
    >>> import tempfile
    >>> path = Path(tempfile.mkdtemp()) / "r.csv"
    >>> rows = "".join(f"{i / 1e4:.4f},1.25\r\n" for i in range(1000))
    >>> _ = path.write_bytes(("# epicycle {...}\r\ntime,motor_current\r\n" + rows).encode())
    >>> need, what = load_estimate(path)
    >>> what, round(need / 1000)
    ('about 1,000 rows × 2 columns', 32)
    """
    from epicycle.config.limits import gigabytes

    path = Path(path)
    size = path.stat().st_size
    suffix = path.suffix.lower()
    try:
        if suffix == ".parquet":
            import pyarrow.parquet as pq

            meta = pq.read_metadata(path)
            names = meta.schema.to_arrow_schema().names
            cols = len([c for c in names if only is None or c in only])
            return 16.0 * meta.num_rows * cols, f"{meta.num_rows:,} rows × {cols} columns"
        if suffix == ".mat":
            import scipy.io

            values = sum(math.prod(shape) for _, shape, _ in scipy.io.whosmat(path))
            return 16.0 * values, f"its {values:,} values"
    except Exception:  # not Parquet, a MATLAB v7.3 file: the reader says so
        return 0.0, ""
    if suffix in (".csv", ".txt"):
        with open(path, "rb") as fh:
            header, skipped = fh.readline(), 0
            while header.startswith(b"#"):  # an epicycle metadata line, comments
                skipped += len(header)
                header = fh.readline()
            data = fh.read(1 << 16).split(b"\n")[:-1]  # whole lines, their "\r" counted
        if not data:
            return 0.0, ""
        cols = header.count(b",") + 1
        rows = round((size - skipped - len(header)) / (sum(map(len, data)) / len(data) + 1))
        return 16.0 * rows * cols, f"about {rows:,} rows × {cols} columns"
    factor = {".json": 5.0, ".tdms": 2.0}.get(suffix, 0.0)
    return factor * size, f"its {gigabytes(size)}"


def check_load(path: str | Path, only: set[str] | None, way_out: str) -> None:
    """Refuse to read ``path`` (the columns ``only``) when :func:`load_estimate` exceeds the memory
    ceiling, before reading it."""
    from epicycle.config.limits import check_memory

    if not Path(path).is_file():  # missing, or a folder: the reader says so
        return
    need, what = load_estimate(path, only)
    check_memory(need, f"{path}: loading {what}", way_out, parameter="path")


def read_table_with_metadata(path: str | Path) -> tuple[dict[str, np.ndarray], str]:
    """Read a file written by :func:`~epicycle.io.write_table_with_metadata`: its float columns
    and metadata."""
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
