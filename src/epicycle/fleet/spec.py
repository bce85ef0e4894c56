"""The two inputs of the fleet engine, as validated models read from TOML.

A **sweep spec** names a base configuration (a preset or a file, plus overrides), the axes to vary
(lists, grids, or random draws from stated distributions with a seed, over any dotted configuration
field — list entries by index, e.g. ``defects.0.depth``), the run (duration, sample rate,
statistics window) and what to record. A **fleet manifest** lists measured records to diagnose,
with ``[defaults]`` that every ``[[records]]`` entry may override.

Both are strict: an unknown key, a wrong type (``file = 7``, ``channels = "motor_current"``) or an
out-of-range value is a :class:`~epicycle.errors.ConfigError` naming the file and the field, on one
line, before anything runs.

Examples
--------
>>> RunSpec(duration=1.0).fs
2000.0
>>> AxisSpec(field="mesh.backlash", grid={"start": 1.0, "stop": 2.0, "num": 3}).deterministic()
[1.0, 1.5, 2.0]
"""

from __future__ import annotations

import copy
import json
import math
import tomllib
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from epicycle.config import Config, format_validation_error, load_config, load_preset, read_text
from epicycle.config.limits import MAX_SWEEP_CASES
from epicycle.errors import ConfigError
from epicycle.fleet.checks import simulated_channel, value_problem


class _Spec(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False, strict=True)


# ---------------------------------------------------------------------------- sweep spec
class BaseSpec(_Spec):
    """The base configuration: exactly one of a preset and a file, plus dotted overrides."""

    preset: str | None = None
    file: str | None = None
    set: dict[str, Any] = Field(default_factory=dict)

    @model_validator(mode="after")
    def _one(self) -> BaseSpec:
        if (self.preset is None) == (self.file is None):
            raise ValueError("give exactly one of base.preset and base.file")
        return self


class RunSpec(_Spec):
    """Model time per case (s), sample rate (Hz), and the start of the statistics window (s)."""

    duration: Annotated[float, Field(gt=0)] = 2.0
    fs: Annotated[float, Field(gt=0)] = 2000.0
    start: Annotated[float, Field(ge=0)] = 0.0

    @model_validator(mode="after")
    def _window(self) -> RunSpec:
        # the samples t = k/fs, k < round(duration·fs), with t ≥ start (SimulationResult.window)
        left = round(self.duration * self.fs) - math.ceil(self.start * self.fs - 1e-9)
        if left < 2:
            raise ValueError(
                f"start = {self.start:g} s leaves {max(left, 0)} sample(s) of the {self.duration:g} s "
                f"run at {self.fs:g} Hz for the statistics (t ≥ start); it needs at least 2: give a "
                "start below the duration"
            )
        return self


class GridSpec(_Spec):
    """``num`` evenly spaced values from ``start`` to ``stop`` (geometric when ``log``)."""

    start: float
    stop: float
    num: Annotated[int, Field(ge=1)]
    log: bool = False

    @model_validator(mode="after")
    def _log(self) -> GridSpec:
        if self.log and (self.start <= 0 or self.stop <= 0):
            raise ValueError("a log grid needs start and stop > 0")
        if self.num > MAX_SWEEP_CASES:  # refused before its points are made
            raise ValueError(
                f"a grid of {self.num:,} points: a sweep holds at most {MAX_SWEEP_CASES:,} cases "
                "(epicycle.config.limits)"
            )
        return self


_DISTRIBUTION_PARAMS = {
    "uniform": ("low", "high"),
    "loguniform": ("low", "high"),
    "normal": ("mean", "std"),
    "choice": ("values",),
}


class RandomSpec(_Spec):
    """Random draws of one axis: uniform/loguniform(low, high), normal(mean, std), choice(values)."""

    distribution: Literal["uniform", "loguniform", "normal", "choice"]
    low: float | None = None
    high: float | None = None
    mean: float | None = None
    std: Annotated[float, Field(gt=0)] | None = None
    values: list[Any] | None = None

    @model_validator(mode="after")
    def _params(self) -> RandomSpec:
        missing = [k for k in _DISTRIBUTION_PARAMS[self.distribution] if getattr(self, k) is None]
        if missing:
            raise ValueError(f"distribution {self.distribution!r} needs {', '.join(missing)}")
        if self.distribution in ("uniform", "loguniform") and not self.low < self.high:
            raise ValueError(f"low ({self.low}) must be below high ({self.high})")
        if self.distribution == "loguniform" and self.low <= 0:
            raise ValueError("loguniform needs low > 0")
        if self.distribution == "choice" and not self.values:
            raise ValueError("choice needs a non-empty values list")
        return self

    def draw(self, rng: np.random.Generator, n: int) -> list[Any]:
        """``n`` draws from ``rng``."""
        if self.distribution == "uniform":
            return rng.uniform(self.low, self.high, n).tolist()
        if self.distribution == "loguniform":
            return np.exp(rng.uniform(math.log(self.low), math.log(self.high), n)).tolist()
        if self.distribution == "normal":
            return rng.normal(self.mean, self.std, n).tolist()
        return [self.values[i] for i in rng.integers(0, len(self.values), n)]


class AxisSpec(_Spec):
    """One swept configuration field and its values: a list, a grid, or random draws."""

    field: str
    values: list[Any] | None = None
    grid: GridSpec | None = None
    random: RandomSpec | None = None

    @model_validator(mode="after")
    def _kind(self) -> AxisSpec:
        given = [k for k in ("values", "grid", "random") if getattr(self, k) is not None]
        if len(given) != 1:
            raise ValueError(f"axis {self.field!r}: give exactly one of values, grid, random")
        if self.values is not None:
            if not self.values:
                raise ValueError(f"axis {self.field!r}: empty values list")
            seen: list[Any] = []
            for v in self.values:
                if v in seen:
                    raise ValueError(f"axis {self.field!r}: duplicate value {v!r}")
                seen.append(v)
        return self

    def deterministic(self) -> list[Any]:
        """The values of a list or grid axis."""
        if self.values is not None:
            return list(self.values)
        g = self.grid
        pts = np.geomspace(g.start, g.stop, g.num) if g.log else np.linspace(g.start, g.stop, g.num)
        return pts.tolist()

    @model_validator(mode="after")
    def _distinct(self) -> AxisSpec:
        """Every value of a list or grid axis once: a value given twice (``start = stop`` in a grid,
        ``nan`` twice) would be one case counted as two."""
        if self.grid is not None:
            g = self.grid
            pts = np.geomspace(g.start, g.stop, g.num) if g.log else np.linspace(g.start, g.stop, g.num)
            same = np.flatnonzero(np.diff(pts) == 0)  # a grid is monotonic: repeats are neighbours
            if same.size:
                raise ValueError(f"axis {self.field!r}: the grid gives {float(pts[same[0]])!r} twice")
        elif self.values is not None:
            seen, keys = set(), set()
            for v in self.values:
                key = json.dumps(v, sort_keys=True, default=str)  # nan equals nan here
                try:
                    twice = v in seen
                    seen.add(v)
                except TypeError:  # a list or table value: by its text
                    twice = False
                if twice or key in keys:
                    raise ValueError(f"axis {self.field!r}: the values give {v!r} twice (each is one case)")
                keys.add(key)
        return self


class RecordSpec(_Spec):
    """What each case records: summary statistics of channels, indicators, the full signals."""

    channels: list[str] = Field(default_factory=lambda: ["motor_current", "generator_current"])
    indicators: bool = True
    signals: bool = False

    @model_validator(mode="after")
    def _known(self) -> RecordSpec:
        for i, name in enumerate(self.channels):
            if not simulated_channel(name):
                raise ValueError(
                    f"channels[{i}] = {name!r} is not a channel of a simulation (motor_current, "
                    "generator_current, sun_speed, vibration, sun_mesh_force_1, …)"
                )
        return self


class SamplingSpec(_Spec):
    """The seed of the random axes and the number of joint draws."""

    seed: int = 0
    n: Annotated[int, Field(ge=1)] = 1


class SweepSpec(_Spec):
    """A validated sweep specification (see the module docstring)."""

    name: str = "sweep"
    base: BaseSpec
    run: RunSpec = RunSpec()
    axes: Annotated[list[AxisSpec], Field(min_length=1)]
    record: RecordSpec = RecordSpec()
    sampling: SamplingSpec = SamplingSpec()

    @model_validator(mode="after")
    def _one_axis_per_field(self) -> SweepSpec:
        fields = [a.field for a in self.axes]
        for i, f in enumerate(fields):
            if f in fields[:i]:
                raise ValueError(f"axes: field {f!r} is swept by two axes (the later would override)")
        return self


# ---------------------------------------------------------------------------- fleet manifest
class RecordDefaults(_Spec):
    """The settings of a fleet record; ``[defaults]`` holds them for every record.

    ``preset`` or ``config`` (a configuration file, relative to the manifest) — at most one,
    ``"paper"`` when neither — with ``set`` overrides; the diagnosis's ``false_alarm_rate`` in
    (0, 0.5) and ``planet1_angle_deg``; how to read the file (``channels``, ``time_column``, ``fs``,
    ``angle_column``, ``tacho_column`` with ``pulses_per_revolution``, ``speed_column``); an
    optional healthy ``baseline`` record.
    """

    preset: str | None = None
    config: str | None = None
    set: dict[str, Any] = Field(default_factory=dict)
    false_alarm_rate: Annotated[float, Field(gt=0, lt=0.5)] = 0.01
    planet1_angle_deg: float | None = None
    channels: list[str] | None = None
    time_column: str | None = None
    fs: Annotated[float, Field(gt=0)] | None = None
    angle_column: str | None = None
    tacho_column: str | None = None
    pulses_per_revolution: Annotated[int, Field(ge=1)] = 1
    speed_column: str | None = None
    baseline: str | None = None

    @model_validator(mode="after")
    def _one_config(self) -> RecordDefaults:
        if self.preset is not None and self.config is not None:
            raise ValueError("give at most one of preset and config")
        return self

    @field_validator("channels")
    @classmethod
    def _diagnosed(cls, channels: list[str] | None) -> list[str] | None:
        from epicycle.diagnosis.applicability import MODEL_CURRENTS

        if channels is not None and not channels:
            raise ValueError("an empty list: name the channels to read, or leave channels out to read all")
        for i, name in enumerate(channels or []):
            if name not in (*MODEL_CURRENTS, "vibration"):
                raise ValueError(
                    f"channels[{i}] = {name!r}: the diagnosis reads the currents "
                    f"{', '.join(MODEL_CURRENTS)} and a 'vibration' channel (the carrier angle, a "
                    "tacho or a speed channel: angle_column, tacho_column, speed_column)"
                )
        return channels

    def read_options(self) -> dict[str, Any]:
        """The keyword arguments of :func:`epicycle.io.read_recording` this entry sets."""
        keys = ("time_column", "fs", "angle_column", "tacho_column", "pulses_per_revolution", "speed_column")
        read = {k: getattr(self, k) for k in keys if getattr(self, k) is not None}
        read["channels"] = self.channels
        return read


class RecordEntry(RecordDefaults):
    """One ``[[records]]`` entry: the record's ``file`` and any setting that differs from the defaults."""

    file: str


class Manifest(_Spec):
    """A validated fleet manifest: ``[defaults]`` and at least one ``[[records]]`` entry."""

    defaults: RecordDefaults = RecordDefaults()
    records: list[RecordEntry] = Field(default_factory=list)

    @field_validator("records", mode="before")
    @classmethod
    def _array_of_tables(cls, records: Any) -> Any:
        if isinstance(records, dict):
            raise ValueError("[records] is one table: write [[records]] (double brackets) before each record")
        return records

    @model_validator(mode="after")
    def _some(self) -> Manifest:
        if not self.records:
            raise ValueError('records: none; add a [[records]] entry (file = "RECORD") for each record')
        return self

    def entries(self) -> list[RecordEntry]:
        """Every record with the defaults filled in (a record's preset or config replaces both of
        the defaults')."""
        out = []
        for r in self.records:
            given = r.model_dump(include=r.model_fields_set)
            base = self.defaults.model_dump(include=self.defaults.model_fields_set)
            if "preset" in given or "config" in given:
                base = {k: v for k, v in base.items() if k not in ("preset", "config")}
            out.append(RecordEntry.model_validate({**base, **given}))
        return out


# ---------------------------------------------------------------------------- loading
def read_toml(path: str | Path) -> dict[str, Any]:
    """The data of a TOML file; a file that is missing, a directory, unreadable, not text or not
    TOML is a :class:`ConfigError` naming it."""
    path = Path(path)
    try:
        return tomllib.loads(read_text(path))
    except tomllib.TOMLDecodeError as err:
        raise ConfigError(f"{path}: not valid TOML: {err}") from None


def _validated(model: type[_Spec], data: dict[str, Any], path: Path):
    try:
        return model.model_validate(data)
    except ValidationError as err:
        raise ConfigError(f"{path}: {format_validation_error(err)}") from None


def set_field(data: Any, dotted: str, value: Any, check_only: bool = False) -> None:
    """Set the dotted field ``dotted`` of plain configuration data in place (list entries by
    index); an unknown field is a :class:`ConfigError`.

    Examples
    --------
    >>> d = {"mesh": {"backlash": 0.0}, "defects": [{"depth": 1e-5}]}
    >>> set_field(d, "defects.0.depth", 2e-5); d["defects"][0]["depth"]
    2e-05
    """
    keys = dotted.split(".")
    node = data
    for i, k in enumerate(keys):
        if isinstance(node, list):
            if not k.isdigit() or int(k) >= len(node):
                raise ConfigError(f"field {dotted!r}: {'.'.join(keys[:i])} has no entry {k}")
            k = int(k)
        elif not isinstance(node, dict) or k not in node:
            raise ConfigError(f"field {dotted!r}: unknown field {'.'.join(keys[: i + 1])!r}")
        if i < len(keys) - 1:
            node = node[k]
        elif not check_only:
            node[k] = value


def resolve(path: str | Path, relative_to: Path) -> Path:
    """``path``, taken relative to the folder ``relative_to`` unless absolute."""
    path = Path(path)
    return path if path.is_absolute() else relative_to / path


def load_spec(path: str | Path) -> tuple[SweepSpec, Config]:
    """Read and validate a sweep spec, and its base configuration; nothing runs yet.

    The values of each axis are checked against the base configuration
    (:func:`~epicycle.fleet.checks.value_problem`): a value no case can take (``"6e7"`` or ``-1``
    for a stiffness, ``3.5`` for a tooth count) is refused here, not by every case. A grid over an
    integer field (tooth counts, ``n_planets``) gives integers, and must fall on whole numbers.

    Raises
    ------
    ConfigError
        An unreadable file, unknown keys or fields, wrong types, empty or duplicated axis values,
        bad distributions, an invalid base — one line naming the file.
    """
    path = Path(path)
    spec = _validated(SweepSpec, read_toml(path), path)
    try:
        if spec.base.preset is not None:
            base = load_preset(spec.base.preset, spec.base.set)
        else:
            base = load_config(resolve(spec.base.file, path.parent), spec.base.set)
    except ConfigError as err:  # the spec names the configuration: say which file it was
        raise ConfigError(f"{path}: base: {err}") from None
    dumped = base.model_dump(mode="json")
    axes = []
    for i, axis in enumerate(spec.axes):
        try:
            set_field(dumped, axis.field, None, check_only=True)
        except ConfigError as err:
            raise ConfigError(f"{path}: axes[{i}]: {err}") from None
        axes.append(_typed_axis(axis, f"{path}: axes[{i}]", dumped, alone=len(spec.axes) == 1))
    if not any(a.random is not None for a in spec.axes) and spec.sampling.n != 1:
        raise ConfigError(f"{path}: sampling.n applies to random axes only")
    return spec.model_copy(update={"axes": axes}), base


def _typed_axis(axis: AxisSpec, where: str, dumped: dict[str, Any], alone: bool) -> AxisSpec:
    """``axis`` with a grid over an integer field as its (integer) values; a ConfigError
    ``where: …`` when a value of the axis fits no case (``alone``: the spec's only axis)."""
    node: Any = dumped
    for k in axis.field.split("."):
        node = node[int(k)] if isinstance(node, list) else node[k]
    integer = isinstance(node, int) and not isinstance(node, bool)
    if integer and axis.grid is not None:
        points = axis.deterministic()
        if not all(float(p).is_integer() for p in points):
            shown = ", ".join(f"{p:g}" for p in points[:4]) + (", …" if len(points) > 4 else "")
            raise ConfigError(f"{where}.grid: {axis.field} is an integer and the grid gives {shown}")
        axis = axis.model_copy(update={"grid": None, "values": [int(p) for p in points]})
    if integer and axis.random is not None and axis.random.distribution != "choice":
        raise ConfigError(
            f"{where}.random: {axis.field} is an integer and {axis.random.distribution} draws are "
            'not: use distribution = "choice" with the values'
        )
    r = axis.random
    if axis.values is not None:
        samples = [(f"values[{j}]", v) for j, v in enumerate(axis.values)]
    elif axis.grid is not None:  # a range holds at both ends or fails at one; a rule: every point
        pts = axis.deterministic()
        ends = [("grid.start", pts[0]), ("grid.stop", pts[-1])]
        samples = ends + ([(f"grid point {p:g}", p) for p in pts[1:-1]] if alone else [])
    elif r.distribution == "choice":
        samples = [(f"random.values[{j}]", v) for j, v in enumerate(r.values)]
    else:
        keys = ("mean",) if r.distribution == "normal" else ("low", "high")
        samples = [(f"random.{k}", getattr(r, k)) for k in keys]

    def configured(value: Any) -> dict[str, Any]:
        data = copy.deepcopy(dumped)
        set_field(data, axis.field, value)
        return data

    problem = value_problem(configured, samples, ranges=r is None or r.distribution == "choice", alone=alone)
    if problem is not None:
        raise ConfigError(f"{where}.{problem}")
    return axis


def record_config(entry: RecordEntry, folder: Path) -> Config:
    """The configuration of a manifest's record (files relative to ``folder``, the manifest's)."""
    if entry.config is not None:
        return load_config(resolve(entry.config, folder), entry.set)
    return load_preset(entry.preset or "paper", entry.set)


def load_manifest(path: str | Path) -> Manifest:
    """Read and validate a fleet manifest, and load the configuration of each record.

    Raises
    ------
    ConfigError
        An unreadable file, unknown keys, wrong types (``defaults = 5``, ``file = 7``,
        ``false_alarm_rate = "high"``), a false-alarm rate outside (0, 0.5), no records — one line
        naming the file and the field.
    """
    path = Path(path)
    manifest = _validated(Manifest, read_toml(path), path)
    try:
        entries = manifest.entries()
    except ValidationError as err:  # a merge that breaks a rule neither part breaks alone
        raise ConfigError(f"{path}: records: {format_validation_error(err)}") from None
    loaded: set[str] = set()  # records mostly share a configuration: load each one once
    for i, entry in enumerate(entries):
        key = json.dumps([entry.preset, entry.config, entry.set], sort_keys=True, default=str)
        if key not in loaded:
            try:
                record_config(entry, path.parent)
            except ConfigError as err:
                raise ConfigError(f"{path}: records[{i}]: {err}") from None
            loaded.add(key)
    return manifest
