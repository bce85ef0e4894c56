"""The dask driver: run the unfinished cases of a sweep or fleet on a cluster, resumably.

Each case runs in a task on a dask.distributed cluster: an embedded ``LocalCluster`` of worker
processes by default, or an existing scheduler given by address, or a client the caller holds
(:class:`RunOptions`). What travels to a worker is the case's data and a reference to the task
function (``epicycle`` must be installed on the workers); the worker writes the case's row itself
(:mod:`epicycle.fleet.store`) and returns a short status. So:

* the client never holds signals — its memory stays flat whatever the number of cases;
* an interrupted run (Ctrl-C, a killed client, ``stop_after``) loses no finished case and leaves
  no half-written file; re-running the same command skips every case that has a row; the summary
  counts the rows on disk when the run ends, also those whose task finished unseen by the client;
* a scheduler given by address is checked before anything is written: a malformed address, or
  one where no scheduler answers within
  :data:`~epicycle.fleet.scheduler.CONNECT_TIMEOUT_S`, is a ``ConfigError``;
* a case whose parameters are invalid or whose solver diverges is recorded as ``failed`` with the
  reason and the others go on. So is a case that kills its worker process (out of memory, a crash)
  once dask gives it up (``KilledWorker``); its batch neighbours run again, one per task.
"""

from __future__ import annotations

import contextlib
import logging
import math
import time
import uuid
from collections.abc import Callable, Iterator
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from epicycle.errors import ConfigError
from epicycle.fleet.cases import case_task, cases, record_tasks
from epicycle.fleet.scheduler import WORKERS_PER_CORE, check_address, max_workers, scheduler_client
from epicycle.fleet.spec import load_manifest, load_spec
from epicycle.fleet.store import (
    base_row,
    case_ids,
    claim,
    recorded,
    remove_stale_temporaries,
    row_stamps,
    short,
    write_cases,
    write_row,
)
from epicycle.fleet.summary import SweepSummary
from epicycle.fleet.tasks import EMBEDDED_WORKER, TaskFn, run_batch, run_case, run_record

logger = logging.getLogger(__name__)

#: ``progress(done, failed, remaining, wall_time_s)``, called on the client after each finished case.
Progress = Callable[[int, int, int, float], None]

# dask starts workers with MALLOC_TRIM_THRESHOLD_=65536 (its pre-spawn environment). Any explicit
# glibc threshold switches off the dynamic mmap threshold, so every large temporary array of a
# simulation is mmap'd and unmapped again: measured 20 % slower per case. The embedded cluster keeps
# dask's one-thread BLAS settings and leaves malloc at its defaults (it must be set before spawning).
# Its workers leave a Ctrl-C to the client (tasks.dask_setup).
WORKER_ENV = {
    "OMP_NUM_THREADS": "1",
    "MKL_NUM_THREADS": "1",
    "OPENBLAS_NUM_THREADS": "1",
    EMBEDDED_WORKER: "1",
}

#: How long the embedded cluster waits for its nanny to bring a killed worker back (see connect).
KEEP_LOST_WORKERS = "1 day"


@dataclass(frozen=True)
class RunOptions:
    """How to run the cases of a sweep or fleet.

    Attributes
    ----------
    scheduler : str, optional
        Address of an existing dask scheduler; None starts an embedded cluster.
    workers : int
        Worker processes of the embedded cluster.
    retry_failed : bool
        Run the cases recorded as failed again (a success replaces the failed row).
    stop_after : int, optional
        Stop (as on Ctrl-C) once this many cases have finished in this invocation.
    batch : int, optional
        Cases per dask task; None picks about 8 tasks per worker (at most 8 cases each).
    client : distributed.Client, optional
        An existing client to use (and leave open); overrides ``scheduler`` and ``workers``.
    progress : callable, optional
        ``progress(done, failed, remaining, wall_time_s)`` after each finished case.
    """

    scheduler: str | None = None
    workers: int = 2
    retry_failed: bool = False
    stop_after: int | None = None
    batch: int | None = None
    client: Any = None
    progress: Progress | None = None

    def __post_init__(self) -> None:
        for name in ("workers", "stop_after", "batch"):
            value = getattr(self, name)
            if value is not None and (isinstance(value, bool) or not isinstance(value, int) or value < 1):
                raise ConfigError(f"{name} must be an integer ≥ 1 (got {value!r})", parameter=name)
        if self.workers > max_workers():
            raise ConfigError(
                f"workers = {self.workers}: more than {WORKERS_PER_CORE} per core of this machine "
                f"({max_workers()}); for more, start a dask cluster and give its scheduler address",
                parameter="workers",
            )
        if self.scheduler is not None:
            check_address(self.scheduler)


def local_cluster(workers: int):
    """The embedded cluster: ``workers`` processes of one thread each (the solver holds a core),
    each warmed up (:func:`epicycle.fleet.tasks.warm_up`) before it takes tasks, also when the
    nanny restarts it."""
    import dask
    from distributed import LocalCluster

    with dask.config.set({"distributed.nanny.pre-spawn-environ": WORKER_ENV}):
        return LocalCluster(
            n_workers=workers,
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",  # scheduler and workers on loopback only: nothing reachable from outside
            dashboard_address="127.0.0.1:0",  # any free loopback port: two sweeps may run at once
            silence_logs=40,
            preload=["epicycle.fleet.tasks"],
        )


@contextlib.contextmanager
def connect(options: RunOptions) -> Iterator[Any]:
    """The client ``options`` asks for; one this opened (and its embedded cluster) is closed."""
    from distributed import Client

    if options.client is not None:
        yield options.client
        return
    if options.scheduler:
        with scheduler_client(options.scheduler) as client:
            yield client
        return
    import dask

    # a LocalCluster closes for good the nanny of a worker that has not come back within
    # ``lost-worker-timeout`` (15 s) of any of its deaths — also while the nanny is restarting
    # it after a later death, which leaves a sweep whose cases kill workers without workers
    with dask.config.set({"distributed.deploy.lost-worker-timeout": KEEP_LOST_WORKERS}):
        cluster = local_cluster(options.workers)
        logger.info("embedded cluster of %d workers at %s", options.workers, cluster.scheduler_address)
        try:
            with Client(cluster) as client:
                yield client
        finally:
            cluster.close()


@contextlib.contextmanager
def reached(options: RunOptions) -> Iterator[RunOptions]:
    """``options`` with the scheduler they name already connected (so that an unreachable one is
    refused before anything is written); the same options when they hold a client or ask for the
    embedded cluster (started only when there is a case to run)."""
    if options.client is not None or not options.scheduler:
        yield options
        return
    with scheduler_client(options.scheduler) as client:
        yield replace(options, client=client)


class _Tally:
    """The counts of one invocation, fed with the short statuses of finished cases."""

    def __init__(self, todo: int, progress: Progress | None) -> None:
        self.todo, self.progress, self.t0 = todo, progress, time.perf_counter()
        self.done = self.failed = 0
        self.times: list[float] = []
        self.failures: list[tuple[str, str]] = []

    def add(self, results: list[dict[str, Any]]) -> None:
        for r in results:
            if not math.isnan(r["wall_time_s"]):
                self.times.append(r["wall_time_s"])
            if r["status"] == "ok":
                self.done += 1
            else:
                self.failed += 1
                self.failures.append((r["case_id"], r["reason"]))
            if self.progress:
                left = self.todo - self.done - self.failed
                self.progress(self.done, self.failed, left, time.perf_counter() - self.t0)

    def summary(
        self, total: int, skipped: int, interrupted: bool, on_disk: tuple[set[str], set[str]], out_dir: Path
    ) -> SweepSummary:
        """The summary, counted from the rows on disk (``on_disk``: the cases of this invocation
        with an ok row, with a new failed row): after an interrupt, tasks the client did not hear
        from may have written theirs."""
        done, failed = on_disk
        seen = {case_id for case_id, _ in self.failures}
        failures = [f for f in self.failures if f[0] in failed]
        for case_id in sorted(failed - seen):
            row = recorded(out_dir, case_id)
            failures.append((case_id, row["reason"] if row else ""))
        wall = time.perf_counter() - self.t0
        return SweepSummary(
            total, skipped, len(done), len(failed), interrupted, wall, tuple(self.times), tuple(failures)
        )


def lost(group: list[dict[str, Any]], err: Exception, out_dir: Path, resubmit) -> list[dict[str, Any]]:
    """Account for a task dask gave up on (``KilledWorker``: its worker process died, by default
    four times, running it — out of memory, a crash). Cases of a batch that wrote their rows before
    that count as what they wrote; the batch's other cases are resubmitted one per task (through
    ``resubmit([task])``) so that a single bad case cannot fail its neighbours; a lone case is
    recorded as failed with the reason. Returns the short statuses to count now."""
    counted, rest = [], []
    for t in group:
        row = recorded(out_dir, t["id"])
        if row is None:
            rest.append(t)
        else:
            counted.append(row)
    if len(group) > 1:
        logger.warning(
            "a task of %d cases lost its worker (%s); %d cases run again one per task",
            len(group),
            type(err).__name__,
            len(rest),
        )
        for t in rest:
            resubmit([t])
        return counted
    reason = str(err).split(". ")[0].strip()
    for t in rest:
        logger.warning("case %s failed: it killed its worker (%s)", t["id"], reason)
        row = base_row(t)
        row.update(status="failed", reason=f"{type(err).__name__}: {reason}", wall_time_s=math.nan)
        write_row(out_dir, row)
        counted.append(short(row))
    return counted


def _run(
    client, todo: list[dict[str, Any]], fn: TaskFn, out_dir: Path, options: RunOptions, tally: _Tally
) -> bool:
    """Submit the cases in batches and count them as they finish; returns whether interrupted."""
    from distributed import as_completed

    n_workers = max(len(client.scheduler_info().get("workers", {})), 1)
    size = options.batch or max(1, min(8, math.ceil(len(todo) / (8 * n_workers))))
    token = uuid.uuid4().hex[:8]  # a new key per invocation: never the cancelled task of an earlier one
    groups: dict[str, list[dict[str, Any]]] = {}

    def submit(group: list[dict[str, Any]]):
        key = f"epicycle-{fn.__name__}-{group[0]['id']}-{len(group)}-{token}"
        groups[key] = group
        return client.submit(run_batch, fn, group, key=key, pure=False)

    futures = as_completed()
    interrupted = False
    try:
        for i in range(0, len(todo), size):
            futures.add(submit(todo[i : i + size]))
        for fut in futures:
            try:
                results = fut.result()
            except Exception as err:  # the task itself failed: its worker died too often
                results = lost(groups[fut.key], err, out_dir, lambda g: futures.add(submit(g)))
            tally.add(results)
            if options.stop_after is not None and tally.done + tally.failed >= options.stop_after:
                interrupted = True
                break
    except KeyboardInterrupt:
        interrupted = True
    finally:
        if interrupted:
            client.cancel(list(futures.futures))
    return interrupted


def execute(
    tasks: list[dict[str, Any]], fn: TaskFn, out_dir: str | Path, options: RunOptions | None = None
) -> SweepSummary:
    """Run ``fn`` over the tasks that have no row yet in ``out_dir`` (all but the ``ok`` ones with
    ``options.retry_failed``) on a dask cluster (default options: :class:`RunOptions`); resumable
    (see the module docstring).

    ``fn`` is a task function (:mod:`epicycle.fleet.tasks`): it writes the case's row and returns
    its short status; it travels by reference, so it must be importable on the workers.
    """
    options = options or RunOptions()
    out_dir = Path(out_dir)
    (out_dir / "cases").mkdir(parents=True, exist_ok=True)
    remove_stale_temporaries(out_dir)
    before = case_ids(out_dir)
    skip = before["ok"] if options.retry_failed else before["ok"] | before["failed"]
    todo = [t for t in tasks if t["id"] not in skip]
    ids = {t["id"] for t in todo}
    stamps = row_stamps(out_dir, ids & before["failed"], "failed")  # failed rows a retry may rewrite
    tally = _Tally(len(todo), options.progress)
    interrupted = False
    if todo:
        try:
            with connect(options) as client:
                interrupted = _run(client, todo, fn, out_dir, options, tally)
        except KeyboardInterrupt:  # while the embedded cluster starts or closes
            interrupted = True
    after = case_ids(out_dir)
    now = row_stamps(out_dir, ids & after["failed"], "failed")
    failed = {i for i, stamp in now.items() if stamps.get(i) != stamp}
    on_disk = (ids & after["ok"], failed)
    return tally.summary(len(tasks), len(tasks) - len(todo), interrupted, on_disk, out_dir)


def sweep(
    spec_path: str | Path,
    out_dir: str | Path,
    options: RunOptions | None = None,
    *,
    task_fn: TaskFn = run_case,
) -> SweepSummary:
    """Run (or resume) the sweep of the spec ``spec_path`` into the folder ``out_dir``.

    The spec and its cases are validated before anything runs; the folder receives ``spec.toml``
    and ``cases.json``, then one row per case (:mod:`epicycle.fleet.store`). ``task_fn`` runs each
    case on a worker (default :func:`~epicycle.fleet.tasks.run_case`).

    Raises
    ------
    ConfigError
        A malformed spec, a folder that holds a different sweep, or a scheduler that does not
        answer (before anything is written).
    """
    spec, base = load_spec(spec_path)
    all_cases = cases(spec, base)
    out = Path(out_dir)
    with reached(options or RunOptions()) as opts:
        claim(out, Path(spec_path).read_text("utf-8"))
        write_cases(out, [{"id": c.id, "params": c.params} for c in all_cases])
        return execute([case_task(c, spec, out) for c in all_cases], task_fn, out, opts)


def fleet_diagnose(
    manifest: str | Path,
    out_dir: str | Path,
    options: RunOptions | None = None,
    *,
    task_fn: TaskFn = run_record,
) -> SweepSummary:
    """Diagnose every record of a manifest on the cluster, resumably (one row per record);
    ``task_fn`` runs each record on a worker (default :func:`~epicycle.fleet.tasks.run_record`).

    Manifest (TOML, see :class:`epicycle.fleet.spec.RecordDefaults` for every key)::

        [defaults]                 # for every record unless it says otherwise
        preset = "paper"           # or config = "gearbox.toml"
        set = {"solver.initial_state" = "operating_point"}
        false_alarm_rate = 0.01
        planet1_angle_deg = 0.0    # carrier angle at which planet 1 is at the reference (optional)
        channels = ["motor_current", "generator_current"]
        [[records]]
        file = "turbine-07.parquet"
        baseline = "turbine-07-healthy.parquet"   # optional

    Raises
    ------
    ConfigError
        A malformed manifest or an invalid configuration of a record, or a scheduler that does
        not answer, before anything runs or is written.
    """
    manifest = Path(manifest)
    tasks = record_tasks(load_manifest(manifest), manifest.parent, out_dir)
    out = Path(out_dir)
    with reached(options or RunOptions()) as opts:
        write_cases(out, [{"id": t["id"], "params": {"file": t["file"]}} for t in tasks])
        return execute(tasks, task_fn, out, opts)
