"""Sweeps, Monte Carlo and fleet diagnosis on dask.distributed — resumable, failure-isolated.

* :mod:`~epicycle.fleet.spec` — the sweep spec and the fleet manifest (validated TOML);
* :mod:`~epicycle.fleet.checks` — what the spec and manifest name, checked before anything runs
  (channel names, axis values against the base configuration), and a folder's ``cases.json``;
* :mod:`~epicycle.fleet.cases` — the cases of a spec and the records of a manifest, named by hash;
* :mod:`~epicycle.fleet.store` — the output folder: one row file per case, status, collection;
* :mod:`~epicycle.fleet.tasks` — what runs on a worker (and its dask preload, ``dask_setup``);
* :mod:`~epicycle.fleet.scheduler` — a scheduler given by address: parsed, then reached in 5 s;
* :mod:`~epicycle.fleet.runner` — the dask driver (:func:`sweep`, :func:`fleet_diagnose`,
  :class:`RunOptions`);
* :mod:`~epicycle.fleet.summary` — :class:`SweepSummary` (a :class:`~epicycle.results.Result`)
  and :func:`plot_sweep`.
"""

from epicycle.fleet.cases import Case, case_task, cases, record_tasks
from epicycle.fleet.runner import RunOptions, execute, fleet_diagnose, local_cluster, sweep
from epicycle.fleet.spec import Manifest, SweepSpec, load_manifest, load_spec
from epicycle.fleet.store import collect, collect_table, status
from epicycle.fleet.summary import SweepSummary, plot_sweep
from epicycle.fleet.tasks import run_case, run_record, warm_up

__all__ = [
    "Case",
    "Manifest",
    "RunOptions",
    "SweepSpec",
    "SweepSummary",
    "case_task",
    "cases",
    "collect",
    "collect_table",
    "execute",
    "fleet_diagnose",
    "load_manifest",
    "load_spec",
    "local_cluster",
    "plot_sweep",
    "record_tasks",
    "run_case",
    "run_record",
    "status",
    "sweep",
    "warm_up",
]
