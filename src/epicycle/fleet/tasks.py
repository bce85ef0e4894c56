"""What runs on a worker: one case or record per call, each writing its own row.

A task function takes a task (plain data, see :mod:`epicycle.fleet.cases`), writes the case's row
with :func:`epicycle.fleet.store.write_row` and returns its short status; it never raises for a bad
case (invalid parameters, a diverging solver, an unreadable record: a ``failed`` row with the
reason). :func:`run_batch` runs several in one dask task.

This module is also the dask preload of a worker (``dask worker ADDRESS --preload
epicycle.fleet.tasks``): :func:`dask_setup` warms the worker up before it takes tasks.
"""

from __future__ import annotations

import contextlib
import math
import os
import signal
import time
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from epicycle.errors import DataError, GeometryWarning
from epicycle.fleet.spec import RecordSpec, RunSpec
from epicycle.fleet.store import base_row, short, write_row

TaskFn = Callable[[dict[str, Any]], dict[str, Any]]

#: Set (to "1") in the environment of the embedded cluster's worker processes (see dask_setup).
EMBEDDED_WORKER = "EPICYCLE_EMBEDDED_WORKER"


def indicators(res, start: float) -> dict[str, float]:
    """Condition indicators of the statistics window ``t >= start``: ripple ratio, kurtosis and
    MATLAB-convention THD of each current; RMS, kurtosis and crest factor of the ring transducer's
    vibration. A channel that is constant or shorter than 16 samples has none."""
    from epicycle.signal import ripple, thd

    out = {}
    m = res.window(start)
    for ch in ("motor_current", "generator_current", "vibration"):
        x = res[ch][m]
        if x.size < 16 or np.ptp(x) == 0:
            continue
        r = ripple(x)
        if ch == "vibration":
            out.update({"ind.vibration.rms": r.ac_rms, "ind.vibration.crest_factor": r.crest_factor})
        else:
            out[f"ind.{ch}.ripple"] = r.ripple_ratio
            out[f"ind.{ch}.thd_matlab_pct"] = thd(x, res.fs).percent
        out[f"ind.{ch}.kurtosis"] = r.kurtosis
    return out


def recorded_run(task: dict[str, Any], work: Callable[[Any, dict[str, Any]], None]) -> dict[str, Any]:
    """Validate the task's configuration, let ``work(config, row)`` fill its row, and write the row
    whatever happens: an invalid parameter, a diverging solver or a bug is recorded as ``failed``
    with its reason, and the sweep goes on. Returns the short status."""
    from epicycle.config import validate_config

    t0 = time.perf_counter()
    row = base_row(task)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", GeometryWarning)
            cfg = validate_config(task["config"])
        work(cfg, row)
    except Exception as err:
        row.update(status="failed", reason=f"{type(err).__name__}: {err}")
    row["wall_time_s"] = time.perf_counter() - t0
    write_row(Path(task["out_dir"]), row)
    return short(row)


def run_case(task: dict[str, Any]) -> dict[str, Any]:
    """Simulate one case and write its row: mean, RMS and peak-to-peak of each recorded channel
    over the statistics window, the energy residual, the indicators, the solver's statistics."""
    from epicycle.dynamics.simulation import simulate

    def work(cfg, row) -> None:
        run, rec = task["run"], task["record"]
        res = simulate(cfg, run["duration"], run["fs"])
        window = res.window(run["start"])
        if window.sum() < 2:
            raise DataError(f"run.start = {run['start']} s leaves fewer than 2 samples of the run")
        for ch in rec["channels"]:
            if ch not in res.channels:
                raise DataError(f"record.channels: no channel {ch!r}")
            x = res[ch][window]
            row[f"out.{ch}.mean"] = float(np.mean(x))
            row[f"out.{ch}.rms"] = float(np.sqrt(np.mean(x * x)))
            row[f"out.{ch}.peak_to_peak"] = float(np.ptp(x))
        row["out.energy_residual"] = res.energy.relative_residual
        if rec["indicators"]:
            row.update(indicators(res, run["start"]))
        for k in ("method", "steps", "segments"):
            row[f"solver.{k}"] = res.solver[k]
        if rec["signals"]:
            signals = Path(task["out_dir"]) / "signals"
            signals.mkdir(parents=True, exist_ok=True)
            res.save(signals / f"{task['id']}.parquet")

    return recorded_run(task, work)


def run_record(task: dict[str, Any]) -> dict[str, Any]:
    """Diagnose one measured record and write its row (a fleet-diagnosis task). A record that does
    not fit its configuration is an ``ok`` row with ``diagnosis_status = "not applicable"`` and the
    reason, and no diagnosis columns (``detected`` … null)."""
    from epicycle.diagnosis.core import DiagnosisSettings, diagnose
    from epicycle.io import read_recording

    def work(cfg, row) -> None:
        kw = task["read"]
        rec = read_recording(task["file"], **kw)
        base = read_recording(task["baseline"], **kw) if task.get("baseline") else None
        settings = DiagnosisSettings(
            false_alarm_rate=task["far"], planet1_angle_deg=task["planet1_angle_deg"]
        )
        res = diagnose(rec, cfg, baseline=base, settings=settings)
        row.update(diagnosis_status=res.status, carrier_hz=res.carrier_hz)
        if res.status != "diagnosed":  # a record that does not fit its configuration
            row.update(reason=res.not_applicable_reason)
            return
        interval, crack = res.severity_interval, res.crack_equivalent
        row.update(
            detected=res.detected,
            location=res.location or "",
            planet=res.planet,
            severity=res.severity or math.nan,
            severity_low=interval[0] if interval else math.nan,
            severity_high=interval[1] if interval else math.nan,
            crack_stiffness_loss=crack[0] if crack else math.nan,
            planet_reason=res.planet_reason,
            carrier_hz=res.carrier_hz,
        )
        for loc, v in res.statistics.items():
            row[f"stat.{loc}"] = v / res.thresholds[loc]

    return recorded_run(task, work)


def run_batch(fn: TaskFn, tasks: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Run several short cases in one dask task (each still writes its own row). ``fn`` travels
    by reference (module and name), so it must be importable on the worker."""
    return [fn(t) for t in tasks]


def warm_up() -> float:
    """Import and load everything a case needs (solver kernel, signal analysis, Parquet writer) by
    running one short case; returns the seconds it took. Without it a worker's first case pays
    about 0.7 s of imports on top of the solver's compiled-code load."""
    import tempfile

    from epicycle.config import load_preset

    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", GeometryWarning)  # the paper preset's, known and documented
        cfg = load_preset("paper", {"solver.initial_state": "operating_point"})
    task = {
        "id": "warm-up",
        "params": {},
        "config": cfg.model_dump(mode="json"),
        "run": RunSpec(duration=0.05).model_dump(),
        "record": RecordSpec().model_dump(),
        "seed": 0,
    }
    with tempfile.TemporaryDirectory() as tmp:
        run_case({**task, "out_dir": tmp})
    return time.perf_counter() - t0


def dask_setup(worker) -> None:
    """Dask preload hook (``dask worker ADDRESS --preload epicycle.fleet.tasks``): warm the worker
    up before it registers, so that no sweep's first tasks pay for imports.

    A worker of the embedded cluster (:data:`EMBEDDED_WORKER` set) also ignores SIGINT: a Ctrl-C
    at the terminal reaches the whole process group, and its client, which stops the run and
    closes the cluster, is the one to act on it (each worker would print a traceback)."""
    if os.environ.get(EMBEDDED_WORKER) == "1":
        with contextlib.suppress(ValueError):  # only the main thread may set a handler
            signal.signal(signal.SIGINT, signal.SIG_IGN)
    warm_up()
