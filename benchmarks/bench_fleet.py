"""Throughput of sweeps on the embedded dask cluster against a serial loop, in the same run.

    python benchmarks/bench_fleet.py                 # 40 cases of 2 s model time, 2 workers
    python benchmarks/bench_fleet.py --memory 10000  # also: 10 000 short cases, client peak memory

Reported: serial wall time of the same cases run in this process (the baseline), the sweep's wall
time on the embedded LocalCluster of 2 worker processes in steady state (the cluster's second sweep
of the same cases; start-up and the first sweep, which pays about a second of warm-up, reported
separately), the ratio, and the per-task overhead (workers × wall − Σ task times)/cases.
With --memory: the client's peak resident memory over a sweep of that many summary-only cases.
"""

from __future__ import annotations

import argparse
import resource
import shutil
import statistics
import tempfile
import time
import warnings
from pathlib import Path

warnings.simplefilter("ignore")

from epicycle.fleet import cases, load_spec, local_cluster, run_case, sweep  # noqa: E402

SPEC = """
name = "bench"
[base]
preset = "paper"
set = {{"solver.initial_state" = "operating_point"}}
[run]
duration = {duration}
fs = {fs}
start = {start}
[[axes]]
field = "controller.set_point"
grid = {{start = 16.0, stop = 24.0, num = {n}}}
[record]
channels = ["generator_current"]
indicators = {indicators}
"""


def write_spec(folder: Path, n: int, duration: float, fs: float, indicators: bool) -> Path:
    p = folder / f"spec-{n}.toml"
    p.write_text(
        SPEC.format(n=n, duration=duration, fs=fs, indicators=str(indicators).lower(), start=duration / 4),
        "utf-8",
    )
    return p


def main() -> None:
    from distributed import Client

    ap = argparse.ArgumentParser()
    ap.add_argument("--cases", type=int, default=40)
    ap.add_argument("--duration", type=float, default=2.0, help="model time per case, s")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--memory", type=int, default=0, help="also run this many short cases")
    args = ap.parse_args()
    tmp = Path(tempfile.mkdtemp())
    spec_path = write_spec(tmp, args.cases, args.duration, 10_000.0, True)
    spec, base = load_spec(spec_path)
    todo = cases(spec, base)
    serial_dir = tmp / "serial"
    (serial_dir / "cases").mkdir(parents=True)
    task = {
        "run": spec.run.model_dump(),
        "record": spec.record.model_dump(),
        "seed": 0,
        "out_dir": str(serial_dir),
    }
    run_case({**task, "id": "warmup", "params": {}, "config": todo[0].config})  # compile/load once
    t0 = time.perf_counter()
    for c in todo:
        run_case({**task, "id": c.id, "params": c.params, "config": c.config})
    serial = time.perf_counter() - t0
    t0 = time.perf_counter()
    cluster = local_cluster(args.workers)  # the embedded cluster epicycle starts by default
    client = Client(cluster)
    client.run(
        lambda: __import__("epicycle.simulation").simulation.simulate(
            __import__("epicycle").load_preset("paper"), 0.01, 1000
        )
    )  # warm every worker
    startup = time.perf_counter() - t0
    first = time.perf_counter()
    sweep(spec_path, tmp / "first", client=client)  # the first sweep of a cluster warms its task path
    first = time.perf_counter() - first
    out = tmp / "sweep"
    t0 = time.perf_counter()
    summary = sweep(spec_path, out, client=client)
    parallel = time.perf_counter() - t0
    busy = sum(summary.task_times_s)
    overhead = (args.workers * parallel - busy) / args.cases
    print(
        f"{args.cases} cases of {args.duration:g} s model time at 10 kHz (paper preset), "
        f"median task {statistics.median(summary.task_times_s):.3f} s"
    )
    print(f"serial loop in this process: {serial:.2f} s")
    print(
        f"embedded cluster, {args.workers} workers: {parallel:.2f} s "
        f"(steady state: the cluster's second sweep; start-up and warm-up {startup:.1f} s and the "
        f"first sweep's {first:.2f} s not included)"
    )
    print(f"throughput ratio: {serial / parallel:.2f}x   (target ≥ 1.8x)")
    print(f"per-task overhead: {1000 * overhead:.1f} ms   (target < 50 ms)")
    if args.memory:
        spec_m = write_spec(tmp, args.memory, 0.05, 1000.0, False)
        rss0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
        t0 = time.perf_counter()
        s = sweep(spec_m, tmp / "memory", client=client)
        rss1 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
        print(
            f"{args.memory} summary-only cases: {s.done} ok, {s.failed} failed in "
            f"{time.perf_counter() - t0:.0f} s; client peak memory {rss1:.0f} MB "
            f"(before the sweep {rss0:.0f} MB; target < 1 GB)"
        )
    client.close()
    cluster.close()
    shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
