"""Specs and worker-side task functions shared by the fleet tests.

The task functions run on dask workers: they reach them by reference (module ``fleet_helpers``,
importable there because spawned worker processes inherit the test process's ``sys.path``), and
they take their instructions from files next to the sweep's output folder, so that what they do
is decided before the sweep starts (no timing).
"""

from __future__ import annotations

import json
import os
import signal
import time
from pathlib import Path

from epicycle.fleet.tasks import run_case

SPEC = """
name = "test"
[base]
preset = "paper"
set = {{"solver.initial_state" = "operating_point"}}
[run]
duration = {duration}
fs = 1000.0
start = 0.2
[[axes]]
field = "mesh.sun_stiffness"
values = [6e7, 1e8, 1.5e8]
[[axes]]
field = "controller.set_point"
grid = {{start = 16.0, stop = 22.0, num = {num}}}
{extra}
[record]
channels = ["generator_current", "sun_speed"]
{record}
"""


def write_spec(folder: Path, name="spec.toml", duration=0.5, num=2, extra="", record="") -> Path:
    path = Path(folder) / name
    path.write_text(SPEC.format(duration=duration, num=num, extra=extra, record=record), "utf-8")
    return path


def _instructions(task) -> dict:
    return json.loads((Path(task["out_dir"]).parent / "instructions.json").read_text())


def give_instructions(out_dir: Path, **data) -> None:
    """What the task functions below do for the sweep writing into ``out_dir``."""
    (Path(out_dir).parent / "instructions.json").write_text(json.dumps(data))


def kill_worker_on_victim(task):
    """``run_case``, except that the case ``victim`` kills its own worker process — every time it
    runs, or only the first time when ``once`` (a marker file records that it did)."""
    ins = _instructions(task)
    if task["id"] == ins["victim"]:
        marker = Path(task["out_dir"]).parent / "killed"
        if not ins["once"]:
            marker.touch()
            os.kill(os.getpid(), signal.SIGKILL)
        try:
            os.close(os.open(marker, os.O_CREAT | os.O_EXCL))
        except FileExistsError:
            pass
        else:
            os.kill(os.getpid(), signal.SIGKILL)
    return run_case(task)


def gated_run_case(task):
    """``run_case`` for the cases listed in ``open``; every other case waits until the dask event
    ``event`` is set and then returns without writing a row (a task still running when the client
    stopped, whose result nobody collects)."""
    from distributed import Event

    ins = _instructions(task)
    if task["id"] in ins["open"]:
        return run_case(task)
    if not Event(ins["event"]).wait(timeout=300):  # a safety net only: the test sets it
        raise RuntimeError("the gate was never opened")
    return {"case_id": task["id"], "status": "failed", "reason": "gated", "wall_time_s": 0.0}


def _wait_for_release(folder: Path, limit_s: float = 300.0) -> None:
    """Until the test creates ``folder/release`` (the limit is a safety net only)."""
    deadline = time.monotonic() + limit_s
    while not (folder / "release").exists() and time.monotonic() < deadline:
        time.sleep(0.02)


def _held(fn, task):
    """``fn(task)`` in one of the slots ``open + held`` (claimed in turn by the tasks that start,
    whatever their order): the ``open`` first ones run and return; the ``held`` next ones write
    their row, mark ``held-<slot>`` and wait for the file ``release`` before returning (tasks that
    finished unseen by the client); a task finding every slot taken waits for the release and
    returns without running. With as many held slots as worker threads, what is on disk when the
    test acts is decided before the run: ``open + held`` rows, the held ones unseen."""
    ins = _instructions(task)
    folder = Path(task["out_dir"]).parent
    slot = None
    for i in range(ins["open"] + ins["held"]):
        try:
            os.close(os.open(folder / f"slot-{i}", os.O_CREAT | os.O_EXCL))
        except FileExistsError:
            continue
        slot = i
        break
    if slot is None:
        _wait_for_release(folder)
        return {"case_id": task["id"], "status": "failed", "reason": "gated", "wall_time_s": 0.0}
    result = fn(task)
    if slot >= ins["open"]:
        (folder / f"held-{slot}").touch()
        _wait_for_release(folder)
    return result


def held_run_case(task):
    """``run_case`` under :func:`_held`."""
    return _held(run_case, task)


def quick_record(task):
    """A fleet task that writes an ok row without diagnosing (the runner's bookkeeping only)."""
    from epicycle.fleet.store import base_row, short, write_row

    row = {**base_row(task), "diagnosis_status": "not run", "wall_time_s": 0.0}
    write_row(Path(task["out_dir"]), row)
    return short(row)


def held_run_record(task):
    """:func:`quick_record` under :func:`_held`."""
    return _held(quick_record, task)


def held_cli(argv: list[str]) -> int:
    """``epicycle ARGV`` (in a process of its own) with the sweep's and the fleet's tasks run
    under :func:`_held`."""
    import epicycle.fleet as fleet
    from epicycle.cli.app import main

    sweep, diagnose = fleet.sweep, fleet.fleet_diagnose
    fleet.sweep = lambda *a, **k: sweep(*a, task_fn=held_run_case, **k)
    fleet.fleet_diagnose = lambda *a, **k: diagnose(*a, task_fn=held_run_record, **k)
    return main(argv)
