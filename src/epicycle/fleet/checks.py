"""Checks of what the fleet commands read, made before anything runs.

* :func:`simulated_channel` — whether a name is a channel some simulation has (a spec's
  ``record.channels``);
* :func:`value_problem` — the first value of a swept axis that no case could take: a wrong type
  (``"6e7"`` for a stiffness, ``3.5`` or ``true`` for a tooth count, a word not among a field's
  choices) and, for listed values and grids, a value out of its field's range (``-1`` H, ``nan``)
  or, when no other axis varies, against a rule across fields (a planet count the teeth cannot
  assemble). A value that fails only with some values of the other axes fails those cases alone;
* :func:`load_cases` — a folder's ``cases.json``, validated (a broken one is a one-line error).
"""

from __future__ import annotations

import json
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

from pydantic import BaseModel, ConfigDict, TypeAdapter, ValidationError

from epicycle.config import Config, GearSetConfig, format_validation_error, read_text
from epicycle.errors import DataError, GeometryWarning


def simulated_channel(name: str) -> bool:
    """Whether a simulation of some configuration has the channel ``name`` (a per-planet channel
    ``NAME_j`` for any planet number j a gear set can have; ``ring_angle`` and ``ring_speed``,
    which a torsional ring adds).

    >>> simulated_channel("sun_mesh_force_2"), simulated_channel("motor_curent")
    (True, False)
    """
    from epicycle.dynamics.layout import KERNEL_SCALARS, LEDGER, PER_PLANET

    fixed = {"carrier_angle", "carrier_speed", "sun_angle", "sun_speed", "ring_angle", "ring_speed"}
    fixed |= {"transmission_error", "vibration", "motor_current", "generator_current", "energy_stored"}
    fixed |= {k for k in KERNEL_SCALARS if k != "stored_energy"} | {f"energy_{k}" for k in LEDGER}
    fixed |= {"rotor_speed", "rotor_angle", "shaft_twist", "generator_speed", "generator_power"}  # a turbine
    fixed |= {"generator_angle", "hss_twist", "hss_spring_energy", "energy_hss_damping_loss"}  # compliant HSS
    if name in fixed:
        return True
    stem, _, number = name.rpartition("_")
    most = max(getattr(m, "le", None) or 0 for m in GearSetConfig.model_fields["n_planets"].metadata)
    per_planet = {*PER_PLANET, "planet_angle", "planet_speed"}
    return stem in per_planet and number.isdigit() and number[0] != "0" and int(number) <= most


#: pydantic's errors of a value's type (besides every ``*_type``)
TYPE_ERRORS = frozenset(
    {"int_from_float", "literal_error", "union_tag_invalid", "union_tag_not_found"}
    | {"extra_forbidden", "missing"}
)
#: pydantic's errors of a value outside its field's own range
RANGE_ERRORS = frozenset(
    {"greater_than", "greater_than_equal", "less_than", "less_than_equal", "finite_number"}
    | {"too_short", "too_long"}
)


def value_problem(
    configured: Callable[[Any], dict[str, Any]],
    samples: list[tuple[str, Any]],
    ranges: bool = True,
    alone: bool = False,
) -> str | None:
    """The first of ``samples`` (label, value) that no case can take, as ``"label: field:
    message"``, or None. ``configured(value)`` is the base configuration's data with the value set.

    A wrong type is always a problem; a value out of its field's range when ``ranges`` (listed
    values and grids: not the parameters of a random draw, whose tails may cross a bound); a rule
    across fields only when the axis varies ``alone`` (with other axes the rule may hold for some
    of their values: those cases fail alone, when they run)."""
    for label, value in samples:
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", GeometryWarning)
                Config.model_validate(configured(value))
        except ValidationError as err:
            kinds = {e["type"] for e in err.errors()}
            typed = any(k.endswith("_type") for k in kinds) or bool(kinds & TYPE_ERRORS)
            ranged = ranges and bool(kinds & RANGE_ERRORS)
            if typed or ranged or (ranges and alone):
                return f"{label}: {format_validation_error(err)}"
    return None


class CaseEntry(BaseModel):
    """One entry of ``cases.json``: a case's id and its parameter values."""

    model_config = ConfigDict(frozen=True, extra="forbid", strict=True)
    id: str
    params: dict[str, Any]


CASES = TypeAdapter(list[CaseEntry])


def load_cases(out_dir: str | Path) -> list[CaseEntry] | None:
    """The validated ``cases.json`` of a sweep or fleet folder, None when it has none.

    Raises
    ------
    DataError
        A ``cases.json`` that is a directory, unreadable, not text, not JSON or not a list of
        ``{"id", "params"}`` entries — one line naming the file and the entry.
    """
    path = Path(out_dir) / "cases.json"
    if not path.exists():
        return None
    try:
        data = json.loads(read_text(path, "the folder's list of cases", DataError))
    except json.JSONDecodeError as err:
        raise DataError(f"{path}: not valid JSON: {err}") from None
    try:
        return CASES.validate_python(data)
    except ValidationError as err:
        raise DataError(f"{path}: {format_validation_error(err)}") from None
