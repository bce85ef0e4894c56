"""Reading input data files and writing results safely.

Data files are read with pandas/pyarrow only (never pickle or eval). Every problem is reported as a
:class:`~epicycle.errors.DataError` that names the file, the column and, where it applies, the row.
Results are written to a temporary file in the target folder and renamed into place, so an
interrupted write never leaves a half-written file behind.
"""

from __future__ import annotations

import math
import os
import secrets
from collections.abc import Callable
from contextlib import suppress
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from epicycle.errors import ConfigError, DataError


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


def check_series(source: str, t, v, value: str, positive: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """A (time, value) input series as contiguous float arrays, checked: at least 2 rows, finite,
    time strictly increasing, values > 0 when ``positive``. ``source`` names it in the errors."""
    t, v = (np.ascontiguousarray(np.ravel(np.asarray(a, dtype=float))) for a in (t, v))
    if t.size != v.size:
        raise DataError(f"{source}: 'time' has {t.size} rows but {value!r} has {v.size}")
    if t.size < 2:
        raise DataError(f"{source}: at least 2 rows are needed (found {t.size})")
    for name, col in (("time", t), (value, v)):
        if not np.isfinite(col).all():
            row = int(np.argmax(~np.isfinite(col)))
            raise DataError(f"{source}: column {name!r}, row {row + 1}: not a finite number ({col[row]})")
    if positive and np.any(v <= 0):
        row = int(np.argmax(v <= 0))
        raise DataError(f"{source}: column {value!r}, row {row + 1}: must be > 0 (got {v[row]})")
    steps = np.diff(t)
    if np.any(steps <= 0):
        row = int(np.flatnonzero(steps <= 0)[0]) + 2
        raise DataError(f"{source}: column 'time', row {row}: time must increase strictly")
    return t, v


def read_torque_series(path: str | Path) -> tuple[np.ndarray, np.ndarray]:
    """Read a prescribed input torque: columns ``time`` (s, strictly increasing) and ``torque`` (N·m).

    Between samples the torque is interpolated linearly; outside the record it is held constant.
    """
    data = read_columns(path, ["time", "torque"])
    return check_series(str(path), data["time"], data["torque"], "torque")


def read_set_point_series(path: str | Path) -> tuple[np.ndarray, np.ndarray]:
    """Read a speed set-point profile: columns ``time`` (s, strictly increasing) and ``set_point``
    (input-member speed, rad/s, > 0); interpolated and held like a torque series."""
    data = read_columns(path, ["time", "set_point"])
    return check_series(str(path), data["time"], data["set_point"], "set_point", positive=True)


def read_profile(
    path: str | Path, x_column: str, value_column: str, domain: str
) -> tuple[np.ndarray, np.ndarray]:
    """A measured error profile: ``x_column`` (degrees of the gear, or seconds) and ``value_column``.

    Angle profiles cover one revolution (values outside [0, 360) wrap, duplicates are an error);
    time profiles must increase strictly. At least 4 rows.
    """
    data = read_columns(path, [x_column, value_column])
    x, v = data[x_column], data[value_column]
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


# ---------------------------------------------------------------------------- a model's data files
@dataclass(frozen=True, eq=False)
class ModelInputs:
    """The data files a configuration names, read: its input series and measured profiles.

    Read them with :func:`read_model_inputs` *before* the model is built: the physics never opens a
    file. Or give the series in memory, ``ModelInputs(set_point_series=(t, w))``: it then replaces
    the configuration's constant torque (``torque_series``, a torque drive) or speed set point
    (``set_point_series``, rad/s of the input member, a controlled DC drive). Series are checked
    like the files (:func:`check_series`). ``profiles`` maps a defect's index in ``config.defects``
    to its (x, value) table.
    """

    torque_series: tuple[np.ndarray, np.ndarray] | None = None
    profiles: dict[int, tuple[np.ndarray, np.ndarray]] = field(default_factory=dict)
    set_point_series: tuple[np.ndarray, np.ndarray] | None = None

    def __post_init__(self) -> None:
        for name, value in (("torque_series", "torque"), ("set_point_series", "set_point")):
            if getattr(self, name) is not None:
                t, v, *extra = getattr(self, name)
                if extra:
                    raise DataError(f"inputs.{name}: expected (time, {value})", parameter="inputs")
                series = check_series(f"inputs.{name}", t, v, value, positive=value == "set_point")
                object.__setattr__(self, name, series)

    def profile(self, index: int) -> tuple[np.ndarray, np.ndarray]:
        """The table of the profile defect ``index``."""
        return self.profiles[index]

    def check(self, config) -> None:
        """Raise :class:`ConfigError` unless every data file ``config`` names has been read and
        every series given drives a member that can follow it."""
        motor, ctrl = config.motor, config.controller
        unread = [
            f"defects[{i}].file = {d.file!r}"
            for i, d in enumerate(config.defects)
            if d.kind == "profile" and i not in self.profiles
        ]
        if motor.kind == "torque" and motor.torque_file and self.torque_series is None:
            unread.insert(0, f"motor.torque_file = {motor.torque_file!r}")
        if ctrl.set_point_file and self.set_point_series is None:
            unread.insert(0, f"controller.set_point_file = {ctrl.set_point_file!r}")
        if unread:
            raise ConfigError(
                f"{unread[0]} has not been read: pass epicycle.io.read_model_inputs(config) to build "
                "the model"
            )
        if self.torque_series is not None and motor.kind != "torque":
            raise ConfigError("a torque series needs motor.kind = 'torque'", parameter="inputs")
        if self.set_point_series is not None and not (motor.kind == "dc_motor" and ctrl.enabled):
            raise ConfigError("a set-point series needs controller.enabled = true", parameter="inputs")


def read_model_inputs(config) -> ModelInputs:
    """Read every data file ``config`` names (``motor.torque_file``, ``controller.set_point_file``,
    profile defects' ``file``).

    Raises
    ------
    DataError
        Naming the file, the column and the row of the first problem.
    """
    series = set_points = None
    if config.motor.kind == "torque" and config.motor.torque_file is not None:
        series = read_torque_series(config.motor.torque_file)
    if config.controller.set_point_file is not None:
        set_points = read_set_point_series(config.controller.set_point_file)
    profiles = {
        i: read_profile(d.file, d.x_column, d.value_column, d.domain)
        for i, d in enumerate(config.defects)
        if d.kind == "profile"
    }
    return ModelInputs(series, profiles, set_points)


# ---------------------------------------------------------------------------- measured records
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
    """

    source: str
    fs: float
    channels: dict
    carrier_angle: np.ndarray | None = None

    @property
    def duration(self) -> float:
        return len(next(iter(self.channels.values()))) / self.fs

    def __getitem__(self, name: str) -> np.ndarray:
        return self.channels[name]


def _columns_from_file(path: Path) -> dict[str, np.ndarray]:
    """Every column of a CSV, Parquet, MAT or TDMS file, or of a simulation saved as JSON, as raw
    arrays (not yet validated)."""
    suffix = path.suffix.lower()
    try:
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
            from nptdms import TdmsFile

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
            return out
    except DataError:
        raise
    except Exception as err:
        raise DataError(f"{path}: cannot be read as {suffix[1:]}: {err}") from None
    raise DataError(f"{path}: unsupported file type {suffix!r} (use .csv, .parquet, .mat, .tdms or .json)")


def _numeric(path: Path, name: str, raw: np.ndarray, kind: str = "channel") -> np.ndarray:
    import pandas as pd

    values = pd.to_numeric(pd.Series(np.ravel(raw)), errors="coerce").to_numpy(dtype=float)
    bad = np.flatnonzero(~np.isfinite(values))
    if bad.size:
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
) -> Recording:
    """Read a record for diagnosis from CSV, Parquet, MATLAB .mat, NI TDMS or an epicycle result.

    Parameters
    ----------
    path : str or Path
    channels : list of str, optional
        Channels to keep (default: ``motor_current``, ``generator_current`` and ``vibration``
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

    Raises
    ------
    DataError
        Missing file or channel, non-numeric or NaN cells, non-monotonic or non-uniform time, no
        sample rate, channels of different lengths — naming the file, channel and row.
    """
    path = Path(path)
    if not path.exists():
        raise DataError(f"{path}: file not found")
    cols = _columns_from_file(path)
    wanted = channels or [c for c in ("motor_current", "generator_current", "vibration") if c in cols]
    if not wanted:
        raise DataError(
            f"{path}: no channel selected and no motor_current/generator_current column "
            f"(columns: {', '.join(k for k in cols if not k.startswith('__'))})"
        )
    for name in [*wanted, *(c for c in (angle_column, tacho_column, speed_column) if c)]:
        if name not in cols:
            avail = ", ".join(k for k in cols if not k.startswith("__"))
            raise DataError(f"{path}: missing channel {name!r} (channels: {avail})")
    data = {name: _numeric(path, name, cols[name]) for name in wanted}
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
            raise DataError(f"{path}: no time column {time_column!r} and no sample rate: give fs")
    if not (np.isfinite(fs) and fs > 0):
        raise DataError(f"{path}: sample rate must be positive (got {fs})")
    angle = None
    if angle_column:
        angle = _carrier_angle(path, angle_column, cols[angle_column])
    elif tacho_column:
        pulse = _numeric(path, tacho_column, cols[tacho_column])
        level = 0.5 * (pulse.min() + pulse.max())
        edges = np.flatnonzero((pulse[1:] >= level) & (pulse[:-1] < level)) + 1
        if edges.size < 3:
            raise DataError(f"{path}: channel {tacho_column!r}: fewer than 3 tacho pulses")
        k = np.arange(edges.size) * 2 * np.pi / pulses_per_revolution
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
        angle = angle_from_speed(speed, float(fs))
    return Recording(str(path), float(fs), data, angle)
