"""Reading measured records: CSV, Parquet, MATLAB .mat, NI TDMS and epicycle results, with
channel selection, sample rate, carrier angle (angle, tacho or speed channel), checked cell by cell."""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from epicycle.errors import DataError
from epicycle.io.files import check_load


def read_columns(path: str | Path, columns: list[str]) -> dict[str, np.ndarray]:
    """Numeric columns of a data file (CSV, Parquet, MAT or TDMS, see :func:`read_recording`),
    each required to exist and to be finite and complete.

    Raises
    ------
    DataError
        Naming the file, the column and, for a bad cell, its row.
    """
    path = Path(path)
    if not path.exists():
        raise DataError(f"{path}: file not found")
    cols = _columns_from_file(path)
    out = {}
    for col in columns:
        if col not in cols:
            avail = ", ".join(k for k in cols if not k.startswith("__"))
            raise DataError(f"{path}: missing column {col!r} (columns: {avail})")
        out[col] = _numeric(path, col, cols[col], "column")
    return out


def column_names(path: str | Path) -> list[str]:
    """Names of the numeric columns of a data file (CSV, Parquet, MAT or TDMS; a TDMS channel by
    its plain name)."""
    path = Path(path)
    if not path.exists():
        raise DataError(f"{path}: file not found")
    cols = _columns_from_file(path)
    names = [k for k, v in cols.items() if not k.startswith("__") and np.asarray(v).dtype.kind in "fiu"]
    return [k for k in names if "/" not in k or k.rsplit("/", 1)[1] not in cols]


@dataclass(frozen=True)
class Recording:
    """A measured (or simulated) record: uniformly sampled channels, optionally a carrier angle.

    Attributes
    ----------
    source : str
        File it came from.
    fs : float
        Sample rate, Hz.
    channels : dict of str to ndarray
    carrier_angle : ndarray or None
        Carrier angle, rad (from an angle channel, or integrated from tacho pulses).
    angle_source : str
        What ``carrier_angle`` was made from: ``"angle channel"`` (the default: a recorded or
        simulated angle) and ``"tacho"`` (once per revolution) have the carrier's own zero (up to
        the offset to planet 1, ``planet1_angle_deg``); an ``"N-pulse tacho"`` (N > 1) or a
        ``"speed channel"`` has an arbitrary zero (the first pulse, the first sample).
    """

    source: str
    fs: float
    channels: dict
    carrier_angle: np.ndarray | None = None
    angle_source: str = "angle channel"

    @property
    def duration(self) -> float:
        return len(next(iter(self.channels.values()))) / self.fs

    def __getitem__(self, name: str) -> np.ndarray:
        return self.channels[name]


def _columns_from_file(path: Path, only: set[str] | None = None) -> dict[str, np.ndarray]:
    """Every column of a CSV, Parquet, MAT or TDMS file, or of a simulation saved as JSON, as raw
    arrays (not yet validated). With ``only``, a Parquet file's other columns are not read (their
    names map to None)."""
    suffix = path.suffix.lower()
    if path.is_dir():
        raise DataError(f"{path}: is a folder, not a data file")
    try:
        if suffix == ".parquet" and only is not None:
            import pyarrow.parquet as pq

            # ParquetFile reads the columns without pyarrow.dataset (0.3 s more to import)
            pf = pq.ParquetFile(path)
            names = pf.schema_arrow.names
            table = pf.read(columns=[c for c in names if c in only], use_threads=True)
            read = {name: _arrow_numpy(table.column(name)) for name in table.column_names}
            return {name: read.get(name) for name in names}
        if suffix in (".csv", ".txt", ".parquet"):
            if suffix != ".parquet":
                with open(path, encoding="utf-8") as fh:
                    first = fh.readline()
                skip = 1 if first.startswith("# epicycle ") else 0
                import pandas as pd

                frame = pd.read_csv(path, skiprows=skip)
            else:
                import pandas as pd

                frame = pd.read_parquet(path)
            return {str(c): frame[c].to_numpy() for c in frame.columns}
        if suffix == ".json":  # a simulation result saved as JSON (epicycle.results)
            import json

            doc = json.loads(path.read_text("utf-8"))
            if not isinstance(doc, dict) or doc.get("kind") != "simulation" or "data" not in doc:
                raise DataError(f"{path}: not a saved simulation result (a .json record must be one)")
            data = doc["data"]
            return {
                "time": np.asarray(data["time"], dtype=float),
                **{k: np.asarray(v, dtype=float) for k, v in data["channels"].items()},
            }
        if suffix == ".mat":
            import scipy.io

            try:
                data = scipy.io.loadmat(path, squeeze_me=True)
            except NotImplementedError:
                raise DataError(
                    f"{path}: MATLAB v7.3 (HDF5) files are not supported; save with -v7"
                ) from None
            return {k: np.atleast_1d(np.asarray(v)) for k, v in data.items() if not k.startswith("__")}
        if suffix == ".tdms":
            return _tdms_columns(path)
    except DataError:
        raise
    except Exception as err:
        raise DataError(f"{path}: cannot be read as {suffix[1:]}: {err}") from None
    raise DataError(f"{path}: unsupported file type {suffix!r} (use .csv, .parquet, .mat, .tdms or .json)")


def _arrow_numpy(column) -> np.ndarray:
    """A pyarrow column as a numpy array: a numeric one without nulls straight from its buffers
    (pyarrow's own ``to_numpy`` imports pandas, 0.4 s, to check for extension types), any
    other through ``to_numpy``."""
    import pyarrow as pa

    kind = column.type
    if column.null_count == 0 and (pa.types.is_floating(kind) or pa.types.is_integer(kind)):
        dtype = np.dtype(kind.to_pandas_dtype())
        parts = [
            np.frombuffer(c.buffers()[1], dtype=dtype, count=len(c), offset=c.offset * dtype.itemsize)
            for c in column.chunks
        ]
        if len(parts) == 1:
            return parts[0]
        return np.concatenate(parts) if parts else np.zeros(0, dtype)
    return column.to_numpy()


class _Collect(logging.Filter):
    """Keeps, and stops, the records npTDMS logs while a file is read (its loggers print them to
    stderr themselves)."""

    def __init__(self) -> None:
        super().__init__()
        self.messages: list[str] = []

    def filter(self, record: logging.LogRecord) -> bool:
        if record.levelno >= logging.WARNING:
            self.messages.append(record.getMessage())
        return False


def _tdms_columns(path: Path) -> dict[str, np.ndarray]:
    """The channels of a TDMS file. npTDMS reports a damaged file (truncated, bad metadata, an
    unknown scaling) through its own loggers, which print to stderr; they are silenced while the
    file is read (a filter on each of its loggers and on their handlers, which loggers created
    during the read share), and a file about which npTDMS warned is refused with its first
    message."""
    from nptdms import TdmsFile

    loggers = [
        logging.getLogger(name)
        for name in list(logging.root.manager.loggerDict)
        if name == "nptdms" or name.startswith("nptdms.")
    ]
    handlers = list({id(h): h for lg in loggers for h in lg.handlers}.values())
    collect = _Collect()
    for target in [*loggers, *handlers]:
        target.addFilter(collect)
    try:
        try:
            out = {}
            with TdmsFile.open(path) as tdms:
                for group in tdms.groups():
                    for ch in group.channels():
                        arr = ch[:]
                        out[f"{group.name}/{ch.name}"] = arr
                        out.setdefault(ch.name, arr)
                        inc = ch.properties.get("wf_increment")
                        if inc:
                            out.setdefault("__wf_increment__", np.array([float(inc)]))
        except Exception as err:
            raise DataError(f"{path}: cannot be read as tdms: {_first_line(str(err))}") from None
    finally:
        for target in [*loggers, *handlers]:
            target.removeFilter(collect)
    if collect.messages:
        raise DataError(f"{path}: a damaged TDMS file (npTDMS: {_first_line(collect.messages[0])})")
    if not out:
        raise DataError(f"{path}: holds no TDMS channel (not a TDMS file, or a damaged one)")
    return out


def _first_line(text: str, limit: int = 160) -> str:
    line = text.strip().splitlines()[0] if text.strip() else ""
    return line if len(line) <= limit else line[: limit - 1] + "…"


def _every_channel(path: Path, cols: dict, skip: set) -> list[str]:
    """The numeric columns of a file but those in ``skip`` (TDMS channels by their plain name)."""
    wanted = [c for c in cols if not c.startswith("__") and "/" not in c and c not in skip]
    wanted = [c for c in wanted if _mostly_numeric(cols[c])]
    if not wanted:
        avail = ", ".join(k for k in cols if not k.startswith("__"))
        raise DataError(f"{path}: no numeric column to analyse (columns: {avail})")
    return wanted


def _mostly_numeric(raw: np.ndarray) -> bool:
    """A numeric column, or a text one whose cells are mostly numbers (a channel with a bad cell
    is a channel: :func:`_numeric` then names the cell)."""
    import pandas as pd

    a = np.ravel(raw)
    if a.dtype.kind in "fiub":
        return True
    if a.dtype.kind not in "OUS" or a.size == 0:
        return False
    return bool(
        np.mean(np.isfinite(pd.to_numeric(pd.Series(a), errors="coerce").to_numpy(dtype=float))) >= 0.5
    )


def _numeric(
    path: Path, name: str, raw: np.ndarray, kind: str = "channel", keep_missing: bool = False
) -> np.ndarray:
    flat = np.ravel(raw)
    if flat.dtype.kind == "f" and keep_missing:  # a float column: only ±inf can be wrong
        values = flat.astype(float, copy=False)
        bad = np.flatnonzero(np.isinf(values))
    elif flat.dtype.kind == "f":  # a float column: NaN and ±inf are wrong (what to_numeric gives)
        values = flat.astype(float, copy=False)
        bad = np.flatnonzero(~np.isfinite(values))
    else:
        import pandas as pd

        values = pd.to_numeric(pd.Series(flat), errors="coerce").to_numpy(dtype=float)
        bad = np.flatnonzero(~np.isfinite(values))
        if keep_missing:  # empty cells stay NaN (a dropout); text and ±inf are refused
            bad = bad[~pd.isna(pd.Series(flat)).to_numpy()[bad]]
    if bad.size:
        import pandas as pd

        row = int(bad[0])
        what = (
            "empty or NaN"
            if pd.isna(pd.Series(np.ravel(raw)).iloc[row])
            else f"not a number ({np.ravel(raw)[row]!r})"
        )
        raise DataError(f"{path}: {kind} {name!r}, row {row + 1}: {what}")
    return values


def _resolution(raw: np.ndarray, t: np.ndarray, step: float) -> tuple[float, str]:
    """The rounding step of a column's values and its cause: a float narrower than float64; else
    float32 values, or fixed decimals, if fine enough for ``step`` (≤ step/12); else float64."""
    top = float(np.max(np.abs(t)))
    dtype = np.asarray(raw).dtype
    if dtype.kind == "f" and dtype.itemsize < 8:
        return float(np.spacing(dtype.type(top))), str(dtype)
    fine = abs(step) / 12
    q32 = float(np.spacing(np.float32(top)))
    if q32 <= fine and np.all(np.abs(t - t.astype(np.float32)) <= q32 / 8):
        return q32, "float32 values"
    for d in range(max(0, math.ceil(-math.log10(fine))) if fine > 0 else 13, 13):
        scaled = t * 10.0**d
        if np.all(np.abs(scaled - np.rint(scaled)) <= 1e-3):
            return max(10.0**-d, float(np.spacing(top))), f"{d} decimals"
    return float(np.spacing(top)), "float64"


def _sample_rate(path: Path, name: str, raw: np.ndarray) -> float:
    """(rows − 1)/span of a time column whose steps are positive and uniform within 0.1 % plus three
    rounding steps of its values (float32 time rounds to 3.8 µs at 60 s: 4 % of a 100 µs step)."""
    t = _numeric(path, name, raw)
    if t.size < 2:
        raise DataError(f"{path}: channel {name!r}: at least 2 rows are needed to find the sample rate")
    steps = np.diff(t)
    dt = float(np.median(steps))
    tol = 1e-3 * abs(dt)
    if np.any(steps <= 0) or np.any(np.abs(steps - dt) > tol):
        quantum, what = _resolution(raw, t, dt)
        if 3 * quantum > 0.25 * abs(dt):
            msg = f"its values ({what}) resolve {quantum:.3g} s, too coarse for a step of {dt:.3g} s"
            raise DataError(f"{path}: channel {name!r}: {msg}: give the sample rate (fs)")
        tol += 3 * quantum
    if np.any(steps <= 0):
        row = int(np.flatnonzero(steps <= 0)[0]) + 2
        raise DataError(f"{path}: channel {name!r}, row {row}: time does not increase")
    jitter = np.abs(steps - dt) > tol
    if np.any(jitter):
        row = int(np.flatnonzero(jitter)[0]) + 2
        raise DataError(
            f"{path}: channel {name!r}, row {row}: non-uniform sampling "
            f"(step {steps[row - 2]:.6g} s against {dt:.6g} s); resample first"
        )
    return (t.size - 1) / float(t[-1] - t[0])


def _carrier_angle(path: Path, name: str, raw: np.ndarray) -> np.ndarray:
    """A carrier angle, rad, unwrapped if it wraps (steps beyond ±π: a 0…2π or −π…π sawtooth, as
    from a tacho) and checked to increase (a record turning backwards, a step back: refused)."""
    a = _numeric(path, name, raw)
    if a.size > 1 and np.any(np.abs(np.diff(a)) > np.pi):
        a = np.unwrap(a, period=2 * np.pi)
    if a.size > 1 and a[-1] == a[0]:
        raise DataError(
            f"{path}: channel {name!r}: the carrier angle does not advance over the record (it "
            f"starts and ends at {a[0]:.6g} rad): the carrier does not turn forwards"
        )
    if a.size > 1 and a[-1] < a[0]:
        raise DataError(
            f"{path}: channel {name!r}: the carrier angle decreases over the record ({a[0]:.6g} to "
            f"{a[-1]:.6g} rad): it turns backwards (negate the channel if its sign is the opposite)"
        )
    steps = np.diff(a)
    quantum = _resolution(raw, a, float(np.median(steps)))[0] if steps.size else 0.0
    back = steps < -2 * quantum  # rounding of the values aside
    if np.any(back):
        i = int(np.flatnonzero(back)[0])
        msg = f"the carrier angle decreases (step {steps[i]:.4g} rad); it must increase"
        raise DataError(f"{path}: channel {name!r}, row {i + 2}: {msg} (rad, unwrapped with period 2π)")
    return a


def read_recording(
    path: str | Path,
    channels: list[str] | None = None,
    time_column: str | None = "time",
    fs: float | None = None,
    angle_column: str | None = None,
    tacho_column: str | None = None,
    pulses_per_revolution: int = 1,
    speed_column: str | None = None,
    all_channels: bool = False,
    keep_missing: bool = False,
) -> Recording:
    """Read a record for diagnosis from CSV, Parquet, MATLAB .mat, NI TDMS or an epicycle result.

    Parameters
    ----------
    path : str or Path
    channels : list of str, optional
        Channels to keep (default: ``motor_current``, ``generator_current``, a PMSG's
        ``stator_current_a/b/c`` and ``vibration``
        where present).
        TDMS channels are named ``group/channel`` or just ``channel``.
    time_column : str or None
        Column of sample times, s (uniform sampling required). Ignored when ``fs`` is given.
    fs : float, optional
        Sample rate, Hz, when the file has no time column.
    angle_column : str, optional
        Carrier angle channel, rad (e.g. ``carrier_angle`` of a simulation result); a wrapped one
        (0…2π) is unwrapped; it must increase.
    tacho_column : str, optional
        Tacho pulse channel: rising edges through the mid level, ``pulses_per_revolution`` per
        carrier revolution, turned into a carrier angle by linear interpolation between pulses.
    pulses_per_revolution : int
        Tacho pulses per carrier revolution.
    speed_column : str, optional
        Carrier speed channel, rad/s, integrated into a carrier angle (trapezoidal rule; the
        angle's zero is the first sample, so planet positions need ``planet1_angle_deg``).
        One of ``angle_column``, ``tacho_column`` and ``speed_column`` is used, in that order.
    all_channels : bool
        Without ``channels``: keep every numeric column but the time, angle, tacho and speed ones.
    keep_missing : bool
        Keep empty or NaN cells of the channels as NaN (dropouts, for a quality check to flag)
        instead of refusing them; text and ±inf cells are still refused.

    Raises
    ------
    DataError
        Missing file or channel, non-numeric or NaN cells, non-monotonic or non-uniform time, no
        sample rate, channels of different lengths — naming the file, channel and row.
    """
    path = Path(path)
    if fs is not None and not (math.isfinite(fs) and fs > 0):
        raise DataError(f"sample rate must be a positive number of Hz (got {fs})", parameter="fs")
    if not path.exists():
        raise DataError(f"{path}: file not found")
    extra = {time_column, angle_column, tacho_column, speed_column} - {None}
    only = {*channels, *extra} if channels else None
    check_load(path, only, "split it into shorter records")
    cols = _columns_from_file(path, only)
    known = ("motor_current", "generator_current", "stator_current_a", "stator_current_b", "stator_current_c")
    wanted = channels or [c for c in (*known, "vibration") if c in cols]
    if all_channels and not channels:
        wanted = _every_channel(path, cols, extra)
    if not wanted:
        raise DataError(
            f"{path}: no channel selected and no motor_current/generator_current column "
            f"(columns: {', '.join(k for k in cols if not k.startswith('__'))})"
        )
    for name in [*wanted, *(c for c in (angle_column, tacho_column, speed_column) if c)]:
        if name not in cols:
            avail = ", ".join(k for k in cols if not k.startswith("__"))
            raise DataError(f"{path}: missing channel {name!r} (channels: {avail})")
    data = {name: _numeric(path, name, cols[name], keep_missing=keep_missing) for name in wanted}
    n = {len(v) for v in data.values()}
    if len(n) != 1:
        raise DataError(f"{path}: channels have different lengths {sorted(n)}")
    n_rows = n.pop()
    if fs is None:
        if time_column and time_column in cols:
            fs = _sample_rate(path, time_column, cols[time_column])
        elif "__wf_increment__" in cols:
            fs = 1.0 / float(cols["__wf_increment__"][0])
        else:
            raise DataError(
                f"{path}: no time column {time_column!r} and no sample rate: give fs", parameter="fs"
            )
    if not (np.isfinite(fs) and fs > 0):
        raise DataError(f"{path}: sample rate must be positive (got {fs})")
    angle, kind = None, "angle channel"
    if angle_column:
        angle = _carrier_angle(path, angle_column, cols[angle_column])
    elif tacho_column:
        pulse = _numeric(path, tacho_column, cols[tacho_column])
        level = 0.5 * (pulse.min() + pulse.max())
        edges = np.flatnonzero((pulse[1:] >= level) & (pulse[:-1] < level)) + 1
        if edges.size < 3:
            raise DataError(f"{path}: channel {tacho_column!r}: fewer than 3 tacho pulses")
        k = np.arange(edges.size) * 2 * np.pi / pulses_per_revolution
        kind = "tacho" if pulses_per_revolution == 1 else f"{pulses_per_revolution}-pulse tacho"
        angle = np.interp(np.arange(n_rows), edges, k, left=np.nan, right=np.nan)
        slope = (k[-1] - k[0]) / (edges[-1] - edges[0])
        head = np.isnan(angle) & (np.arange(n_rows) < edges[0])
        angle[head] = k[0] - slope * (edges[0] - np.flatnonzero(head))
        tail = np.isnan(angle)
        angle[tail] = k[-1] + slope * (np.flatnonzero(tail) - edges[-1])
    elif speed_column:
        from epicycle.signal.orders import angle_from_speed

        speed = _numeric(path, speed_column, cols[speed_column])
        if speed.size != n_rows:
            raise DataError(f"{path}: channel {speed_column!r} has {speed.size} rows, the channels {n_rows}")
        slow = np.flatnonzero(speed <= 0)
        if slow.size:
            raise DataError(
                f"{path}: channel {speed_column!r}, row {int(slow[0]) + 1}: carrier speed "
                f"{speed[slow[0]]:.6g} rad/s; the carrier must turn forwards (speed > 0)"
            )
        angle, kind = angle_from_speed(speed, float(fs)), "speed channel"
    return Recording(str(path), float(fs), data, angle, kind)
