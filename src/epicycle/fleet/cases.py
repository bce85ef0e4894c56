"""The cases of a sweep and the records of a fleet, named by the hash of what defines them.

A case's id is a hash of its full configuration, run settings and recording settings, so that the
same spec gives the same ids in any process, a changed parameter gives a new id, and a re-run can
tell which cases are finished from the row files alone. A fleet record's id also covers the
record file's size and modification time, so an edited record is diagnosed again.

A *task* is the plain data a worker needs to run one case or record (see
:mod:`epicycle.fleet.tasks`); its ``"id"`` is the case id.
"""

from __future__ import annotations

import copy
import hashlib
import itertools
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from epicycle.config import Config
from epicycle.config.limits import MAX_SIGNAL_BYTES, MAX_SWEEP_CASES, gigabytes
from epicycle.errors import EpicycleError, ResourceError
from epicycle.fleet.spec import Manifest, SweepSpec, record_config, resolve, set_field


@dataclass(frozen=True)
class Case:
    """One case: its id (hash of everything that defines it), parameter values and config data."""

    id: str
    params: dict[str, Any]
    config: dict[str, Any]


def content_id(data: Any) -> str:
    """A 16-hex-digit name of plain data: equal data (dict order aside) give equal names.

    Examples
    --------
    >>> content_id({"a": 1, "b": 2}) == content_id({"b": 2, "a": 1})
    True
    >>> content_id({"a": 1}) == content_id({"a": 2})
    False
    """
    blob = json.dumps(data, sort_keys=True, default=str)
    return hashlib.sha256(blob.encode()).hexdigest()[:16]


def _axis_sizes(spec: SweepSpec) -> list[int]:
    return [len(a.values) if a.values is not None else a.grid.num for a in spec.axes if a.random is None]


def case_count(spec: SweepSpec) -> int:
    """The number of cases the axes define (before any is built): the product of the list/grid
    axes' lengths, times ``sampling.n`` when there are random axes (an upper bound: repeated draws
    are listed once)."""
    n = math.prod(_axis_sizes(spec))
    return n * spec.sampling.n if any(a.random is not None for a in spec.axes) else n


def check_size(spec: SweepSpec, base: Config) -> int:
    """Check a sweep against the ceilings of :mod:`epicycle.config.limits` before any case is
    built: its number of cases, the memory of one case (a run held in memory on a worker) and
    the signals it writes with ``record.signals``; returns the number of cases.

    Raises
    ------
    ResourceError
        Above a ceiling, with the estimate and a way out.
    """
    from epicycle.dynamics.simulation import check_run, column_count

    n = case_count(spec)
    if n > MAX_SWEEP_CASES:
        sizes = _axis_sizes(spec)
        product = " × ".join(map(str, sizes)) + " values of its axes" if sizes else "random axes"
        if any(a.random is not None for a in spec.axes):
            product += f" × sampling.n = {spec.sampling.n}"
        raise ResourceError(
            f"sweep {spec.name!r}: {n:,} cases ({product}), "
            f"more than {MAX_SWEEP_CASES:,} (epicycle.config.limits): fewer axis values or grid points, "
            "random axes with a smaller sampling.n, or several sweeps"
        )
    run = spec.run
    try:
        samples = check_run(base, run.duration, run.fs)
    except EpicycleError as err:  # the spec's fields, not simulate's arguments
        raise type(err)(f"sweep {spec.name!r}: run.duration and run.fs: {err}") from None
    if spec.record.signals:
        per_case = 8 * samples * column_count(base)
        if n * per_case > MAX_SIGNAL_BYTES:
            raise ResourceError(
                f"sweep {spec.name!r}: record.signals = true writes about {gigabytes(n * per_case)} of "
                f"signals ({n:,} cases × {samples:,} samples), more than {gigabytes(MAX_SIGNAL_BYTES)} "
                "(epicycle.config.limits): a summary-only sweep (record.signals = false), fewer cases "
                "or shorter runs"
            )
    return n


def cases(spec: SweepSpec, base: Config) -> list[Case]:
    """Every case of the sweep: the product of the list/grid axes, times ``sampling.n`` joint
    draws of the random axes (seeded), in that order. Draws that repeat a case already listed
    (a ``choice`` axis drawing the same values twice) are listed once. The sweep's size is
    checked first (:func:`check_size`)."""
    check_size(spec, base)
    det = [a for a in spec.axes if a.random is None]
    ran = [a for a in spec.axes if a.random is not None]
    rng = np.random.default_rng(spec.sampling.seed)
    draws = [a.random.draw(rng, spec.sampling.n) for a in ran]
    combos = list(itertools.product(*(a.deterministic() for a in det))) if det else [()]
    base_data = base.model_dump(mode="json")
    run, rec = spec.run.model_dump(), spec.record.model_dump()
    out: dict[str, Case] = {}
    for combo in combos:
        for j in range(spec.sampling.n if ran else 1):
            params = {a.field: v for a, v in zip(det, combo, strict=True)}
            params.update({a.field: d[j] for a, d in zip(ran, draws, strict=True)})
            data = copy.deepcopy(base_data)
            for field, value in params.items():
                set_field(data, field, value)
            case_id = content_id({"config": data, "run": run, "record": rec})
            out.setdefault(case_id, Case(case_id, params, data))
    return list(out.values())


def case_task(case: Case, spec: SweepSpec, out_dir: str | Path) -> dict[str, Any]:
    """The task that simulates ``case`` and writes its row under ``out_dir``."""
    return {
        "id": case.id,
        "params": case.params,
        "config": case.config,
        "run": spec.run.model_dump(),
        "record": spec.record.model_dump(),
        "seed": spec.sampling.seed,
        "out_dir": str(out_dir),
    }


def record_tasks(manifest: Manifest, folder: Path, out_dir: str | Path) -> list[dict[str, Any]]:
    """The tasks that diagnose each record of ``manifest`` (file names relative to ``folder``,
    the manifest's folder) and write their rows under ``out_dir``.

    Raises
    ------
    ConfigError
        A record's configuration (preset, file or overrides) is invalid.
    """
    tasks = []
    for entry in manifest.entries():
        cfg = record_config(entry, folder).model_dump(mode="json")
        file = resolve(entry.file, folder)
        stat = file.stat() if file.exists() else None
        read = entry.read_options()
        identity = [str(file), stat.st_size if stat else 0, stat.st_mtime if stat else 0, cfg, read]
        identity += [entry.baseline, entry.false_alarm_rate, entry.planet1_angle_deg]
        tasks.append(
            {
                "id": content_id(identity),
                "file": str(file),
                "baseline": str(resolve(entry.baseline, folder)) if entry.baseline else None,
                "config": cfg,
                "read": read,
                "far": entry.false_alarm_rate,
                "planet1_angle_deg": entry.planet1_angle_deg,
                "out_dir": str(out_dir),
            }
        )
    return tasks
