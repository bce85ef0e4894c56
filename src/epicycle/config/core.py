"""Typed, frozen, validated configuration of a planetary-gear simulation.

A :class:`Config` holds everything a simulation needs: the gear set, the mesh model, the input drive
(DC motor or prescribed torque), the generator and load on the output member, the speed controller,
the defects and the solver settings. All values are SI (metres, kilograms, seconds, newtons, volts,
amperes, ohms, henries, radians) unless the field name says otherwise (``_deg``).

Configurations load from TOML files (:func:`load_config`) or bundled presets (:func:`load_preset`),
accept dotted overrides (``gear_set.sun_teeth=19``) and dump back to TOML (:func:`dump_toml`) so that
``load(dump(c)) == c``. A TOML file may start with ``extends = "PRESET"`` to change only a few values
of a preset.

Examples
--------
>>> from epicycle.config import load_preset
>>> cfg = load_preset("nrel-5mw")
>>> cfg.gear_set.sun_teeth, cfg.gear_set.ring_teeth
(19, 56)
>>> cfg.with_overrides({"gear_set.n_planets": 4})  # doctest: +ELLIPSIS
Traceback (most recent call last):
...
epicycle.errors.ConfigError: gear_set: assembly condition violated: (Z_s + Z_r)·ψ_n/360° = 18.75 ...
"""

from __future__ import annotations

import math
import tomllib
from importlib import resources
from pathlib import Path
from typing import Any, get_args

import tomli_w
from pydantic import BaseModel, Field, ValidationError, model_validator

from epicycle.config.bearing_defects import BearingDefect, bearing_defect_violations
from epicycle.config.bearing_geometry import BearingGeometrySet
from epicycle.config.bearings import BearingsConfig, planar_violations
from epicycle.config.defects import Defect
from epicycle.config.housing import HousingConfig
from epicycle.config.sections import (
    ControllerConfig,
    GearSetConfig,
    GeneratorConfig,
    LoadConfig,
    MeshConfig,
    ModelConfig,
    MotorConfig,
    Section,
    SolverConfig,
    VibrationConfig,
)
from epicycle.config.turbine import (
    DrivetrainConfig,
    RotorConfig,
    TurbineControllerConfig,
    WindConfig,
    turbine_violation,
)
from epicycle.errors import ConfigError, EpicycleError


class Config(Section):
    """A complete, validated simulation configuration."""

    name: str = ""
    description: str = ""
    gear_set: GearSetConfig
    mesh: MeshConfig
    motor: MotorConfig = MotorConfig()
    generator: GeneratorConfig = GeneratorConfig()
    load: LoadConfig = LoadConfig()
    controller: ControllerConfig = ControllerConfig()
    defects: tuple[Defect, ...] = Field(default=(), strict=False)  # a TOML array; each defect strict
    model: ModelConfig = ModelConfig()
    solver: SolverConfig = SolverConfig()
    vibration: VibrationConfig = VibrationConfig()
    bearing_geometry: BearingGeometrySet | None = None  # rolling-element geometry: config/bearing_geometry.py
    bearings: BearingsConfig = BearingsConfig()
    bearing_defects: tuple[BearingDefect, ...] = Field(default=(), strict=False)  # config/bearing_defects.py
    housing: HousingConfig = HousingConfig()  # accelerometers on the housing: config/housing.py
    # a wind turbine around the stage (config/turbine.py): present only for a turbine
    rotor: RotorConfig | None = None
    wind: WindConfig | None = None
    drivetrain: DrivetrainConfig | None = None
    turbine_controller: TurbineControllerConfig | None = None

    @model_validator(mode="after")
    def _cross_checks(self) -> Config:
        turbine = turbine_violation(self)
        if turbine is not None:
            raise ValueError(turbine)
        gs = self.gear_set
        for i, d in enumerate(self.defects):
            if d.planet is not None and d.planet > gs.n_planets:
                raise ValueError(f"defects[{i}].planet = {d.planet} but the set has {gs.n_planets} planets")
            if d.kind in ("spall", "crack", "chipped"):
                teeth = {"sun": gs.sun_teeth, "planet": gs.planet_teeth, "ring": gs.ring_teeth}[d.gear]
                if d.tooth > teeth:
                    raise ValueError(f"defects[{i}].tooth = {d.tooth} but the {d.gear} has {teeth} teeth")
        mesh = self.mesh
        needs_eps = mesh.stiffness_model == "rectangular" or any(
            d.kind == "crack" and d.width_deg is None for d in self.defects
        )
        if gs.profile_shifted and needs_eps and None in (mesh.sun_contact_ratio, mesh.ring_contact_ratio):
            raise ValueError(
                "a profile-shifted set needs mesh.sun_contact_ratio and mesh.ring_contact_ratio (the "
                "rectangular stiffness and a crack's default width use them; the estimate from "
                "standard addenda does not hold for shifted teeth)"
            )
        motor = self.motor
        if motor.kind == "dc_motor":
            if not math.isclose(motor.torque_constant, motor.back_emf_constant, rel_tol=1e-9):
                if not self.model.paper_literal:
                    raise ValueError(
                        f"motor.torque_constant ({motor.torque_constant}) must equal "
                        f"motor.back_emf_constant ({motor.back_emf_constant}) in SI units; "
                        "otherwise the motor creates or destroys energy"
                    )
        else:
            if self.controller.enabled:
                raise ValueError("controller.enabled needs motor.kind = 'dc_motor'")
            if motor.torque_file is not None and motor.torque != 0.0:
                raise ValueError("give either motor.torque or motor.torque_file, not both")
        if self.model.paper_literal:
            missing = [
                k
                for k in ("sun_pitch_radius", "planet_pitch_radius", "carrier_radius")
                if getattr(gs, k) is None
            ]
            if missing:
                raise ValueError(f"model.paper_literal needs gear_set.{', gear_set.'.join(missing)}")
            if gs.ring_support != "fixed":
                raise ValueError("model.paper_literal needs gear_set.ring_support = 'fixed'")
            if self.model.drive != "sun":
                raise ValueError("model.paper_literal needs model.drive = 'sun' (the paper's rig)")
            if self.generator.reaction_torque or self.model.mesh_phase != "time":
                raise ValueError(
                    "model.paper_literal uses the printed equations: set "
                    "generator.reaction_torque = false and model.mesh_phase = 'time'"
                )
        if self.nominal_input_speed is None and self.model.mesh_phase == "time":
            raise ValueError(
                "model.mesh_phase = 'time' needs a speed: model.nominal_input_speed or an enabled "
                "controller's set_point (with a set_point_file: model.nominal_input_speed)"
            )
        for message in planar_violations(self) + bearing_defect_violations(self):
            raise ValueError(message)
        return self

    # ------------------------------------------------------------------ convenience
    @property
    def nominal_input_speed(self) -> float | None:
        """Input-member speed used for the nominal kinematics, rad/s (None if none is defined)."""
        if self.model.nominal_input_speed is not None:
            return self.model.nominal_input_speed
        if self.controller.enabled and self.controller.set_point > 0:
            return self.controller.set_point
        return None

    def with_overrides(self, overrides: dict[str, Any]) -> Config:
        """Return a copy with dotted-key overrides applied, e.g. ``{"mesh.backlash": 1e-5}``."""
        data = self.model_dump(mode="python")
        apply_overrides(data, overrides)
        return validate_config(data)

    def replace(self, **changes: Any) -> Config:
        """A copy with whole fields replaced, validated like a loaded file.

        ``changes`` maps top-level field names to new values: a section object or a dict of its
        keys, a tuple of defects, a name. Unlike ``model_copy(update=...)`` the result is checked in
        full (cross-field rules included) and a bad value raises :class:`ConfigError`.

        >>> from epicycle.config import load_preset
        >>> cfg = load_preset("nrel-5mw").replace(name="variant")
        >>> cfg.name
        'variant'
        """
        unknown = sorted(set(changes) - set(type(self).model_fields))
        if unknown:
            raise ConfigError(f"unknown configuration field {unknown[0]!r}")
        data = self.model_dump(mode="python")
        for key, value in changes.items():
            data[key] = _plain(value)
        return validate_config(data)

    def with_defects(self, *defects: Any) -> Config:
        """A copy whose defects are exactly ``defects`` (none: a healthy gearbox), validated.

        >>> from epicycle.config import Spall, load_preset
        >>> cfg = load_preset("nrel-5mw").with_defects(Spall(gear="sun", tooth=2, depth=2e-5))
        >>> cfg.defects[0].gear, cfg.defects[0].planet
        ('sun', None)
        """
        return self.replace(defects=tuple(defects))

    def to_toml(self) -> str:
        """The complete configuration as TOML text (loads back to an equal object)."""
        return dump_toml(self)


# ---------------------------------------------------------------------- loading and dumping

PRESETS = (
    "paper",
    "paper-literal",
    "nrel-5mw",
    "dtu-5mw",
    "lp99",
    "nrel-5mw-turbine",
    "nrel-5mw-pmsg",
    "nrel-5mw-turbine-pmsg",
)


def _location(loc: tuple) -> str:
    """A pydantic error location as a TOML reader writes it: ``records[0].file``,
    ``defects[1].depth`` (the defect's kind, pydantic's union tag, left out)."""
    out = ""
    for i, part in enumerate(loc):
        if isinstance(part, int):
            out += f"[{part}]"
        elif str(part).startswith("function-after"):
            continue
        elif i > 0 and isinstance(loc[i - 1], int) and part in _DEFECT_KINDS and i < len(loc) - 1:
            continue  # the tag of the discriminated union of defects: not a key of the file
        else:
            out += f".{part}" if out else str(part)
    return out


_DEFECT_KINDS = frozenset(
    get_args(kind.model_fields["kind"].annotation)[0] for kind in get_args(get_args(Defect)[0])
)

_TYPE_MESSAGES = {  # pydantic's words for the Python type, in the terms of a file
    "tuple_type": "Input should be a list",
    "list_type": "Input should be a list",
    "dict_type": "Input should be a table of keys and values",
    "model_type": "Input should be a table of keys and values",
    "model_attributes_type": "Input should be a table of keys and values",
}


def format_validation_error(err: ValidationError) -> str:
    """A pydantic validation error as one line: ``field.path: message (got value)`` per problem,
    joined by ``; `` (unknown keys and missing values worded plainly; list entries by index in
    brackets, ``records[0].file``)."""
    parts = []
    for e in err.errors():
        loc = _location(e["loc"])
        msg = _TYPE_MESSAGES.get(e["type"], e["msg"].removeprefix("Value error, "))
        if e["type"] == "extra_forbidden":
            msg = "unknown key"
        elif e["type"] == "missing":
            msg = "required value missing"
        inp = e.get("input")
        shown = "" if e["type"] in ("missing", "value_error") or isinstance(inp, dict) else f" (got {inp!r})"
        parts.append(f"{loc}: {msg}{shown}" if loc else f"{msg}{shown}")
    return "; ".join(parts)


def _plain(value: Any) -> Any:
    """Section objects and defects as the dictionaries a configuration is validated from."""
    if isinstance(value, BaseModel):
        return value.model_dump(mode="python")
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    return value


def validate_config(data: dict[str, Any], source: str = "") -> Config:
    """Validate a plain dictionary into a :class:`Config`, raising :class:`ConfigError`."""
    try:
        return Config.model_validate(data)
    except ValidationError as err:
        prefix = f"{source}: " if source else ""
        raise ConfigError(prefix + format_validation_error(err)) from None


def _deep_merge(base: dict[str, Any], top: dict[str, Any]) -> dict[str, Any]:
    out = dict(base)
    for key, value in top.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = _deep_merge(out[key], value)
        else:
            out[key] = value
    return out


def _preset_text(name: str) -> str:
    if name not in PRESETS:
        raise ConfigError(f"unknown preset {name!r}; available: {', '.join(PRESETS)}")
    return resources.files("epicycle.presets").joinpath(f"{name}.toml").read_text("utf-8")


def _load_dict(text: str, source: str, base_dir: Path | None, depth: int = 0) -> dict[str, Any]:
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise ConfigError(f"{source}: not valid TOML: {err}") from None
    parent = data.pop("extends", None)
    if parent is not None:
        if not isinstance(parent, str) or depth > 8:
            raise ConfigError(f"{source}: extends must name a preset (got {parent!r})")
        if parent not in PRESETS:
            known = ", ".join(PRESETS)
            raise ConfigError(f"{source}: extends = {parent!r}: unknown preset; available: {known}")
        data = _deep_merge(_load_dict(_preset_text(parent), parent, None, depth + 1), data)
    if base_dir is not None:  # data files named in a config resolve against its folder
        motor, controller = data.get("motor"), data.get("controller")
        targets = [(motor, "torque_file")] if isinstance(motor, dict) else []
        targets += [(controller, "set_point_file")] if isinstance(controller, dict) else []
        turbine_files = (("wind", "file"), ("rotor", "table_file"), ("turbine_controller", "discon_file"))
        turbine_files += (("turbine_controller", "file"),)
        for section, key in turbine_files:
            table = data.get(section)  # a turbine's files (config/turbine.py)
            targets += [(table, key)] if isinstance(table, dict) else []
        rotor, gen = data.get("rotor"), data.get("generator")
        if isinstance(rotor, dict) and isinstance(rotor.get("deck"), str) and ":" not in rotor["deck"]:
            targets.append((rotor, "deck"))
        discon = gen.get("discon_file") if isinstance(gen, dict) else None
        if isinstance(discon, str) and ":" not in discon:  # the controller a PMSG runs under
            targets.append((gen, "discon_file"))
        defects = data.get("defects")  # wrong types are the validation's to report, below
        targets += [(d, "file") for d in defects if isinstance(d, dict)] if isinstance(defects, list) else []
        for table, key in targets:
            if isinstance(table.get(key), str) and not Path(table[key]).is_absolute():
                table[key] = str((base_dir / table[key]).resolve())
    return data


def load_preset(name: str, overrides: dict[str, Any] | None = None) -> Config:
    """Load a bundled preset (``paper``, ``paper-literal``, ``nrel-5mw``, ``dtu-5mw``, ``lp99``,
    ``nrel-5mw-turbine``, ``nrel-5mw-pmsg``, ``nrel-5mw-turbine-pmsg``)."""
    data = _load_dict(_preset_text(name), f"preset {name}", None)
    if overrides:
        apply_overrides(data, overrides)
    return validate_config(data, f"preset {name}")


def read_text(path: str | Path, what: str = "a TOML file", error: type[EpicycleError] = ConfigError) -> str:
    """The text of the file ``path``; a file that is missing, a directory, unreadable or not
    UTF-8 is an ``error`` naming it (``what``: what the file should be, for the message)."""
    path = Path(path)
    try:
        return path.read_text("utf-8")
    except FileNotFoundError:
        raise error(f"{path}: file not found") from None
    except IsADirectoryError:
        raise error(f"{path}: is a directory, not {what}") from None
    except UnicodeDecodeError:
        raise error(f"{path}: not a text file (not UTF-8)") from None
    except OSError as err:
        raise error(f"{path}: cannot read: {err.strerror or err}") from None


def load_config(path: str | Path, overrides: dict[str, Any] | None = None) -> Config:
    """Load a TOML configuration file (relative file paths inside resolve against its folder)."""
    path = Path(path)
    data = _load_dict(read_text(path), str(path), path.parent)
    if overrides:
        apply_overrides(data, overrides)
    return validate_config(data, str(path))


def apply_overrides(data: dict[str, Any], overrides: dict[str, Any]) -> None:
    """Set dotted keys (``section.key``) in a nested configuration dictionary, in place."""
    for dotted, value in overrides.items():
        keys = dotted.split(".")
        if not all(keys):
            raise ConfigError(f"override {dotted!r}: malformed key", parameter="overrides")
        node = data
        for k in keys[:-1]:
            child = node.get(k)
            if child is None:
                child = node[k] = {}
            if not isinstance(child, dict):
                raise ConfigError(f"override {dotted!r}: {k} is not a section", parameter="overrides")
            node = child
        node[keys[-1]] = value


def parse_override(text: str) -> tuple[str, Any]:
    """Parse ``key=value`` from the command line; the value is read as a TOML value if it can be.

    >>> parse_override("mesh.backlash=2e-5")
    ('mesh.backlash', 2e-05)
    >>> parse_override("model.drive=carrier")
    ('model.drive', 'carrier')
    """
    key, sep, raw = text.partition("=")
    key = key.strip()
    if not sep or not key:
        raise ConfigError(f"override {text!r}: expected section.key=value", parameter="overrides")
    raw = raw.strip()
    try:
        value = tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw
    return key, value


def dump_toml(config: Config) -> str:
    """Serialise a configuration to TOML. Unset optional values (None) are omitted."""
    data = config.model_dump(mode="json", exclude_none=True)
    return tomli_w.dumps(data)


def config_from_toml(text: str, source: str = "<toml>") -> Config:
    """Parse TOML text (as written by :func:`dump_toml`) into a :class:`Config`."""
    return validate_config(_load_dict(text, source, None), source)

