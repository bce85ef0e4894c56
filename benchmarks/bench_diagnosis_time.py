"""The time of one diagnosis of a 60 s, 10 kHz record (issue 11: ≤ 5 s maximum on 2 cores,
severity and interval included), against a plain baseline measured in the same run: the
simulation of the same record.

    python benchmarks/bench_diagnosis_time.py                     # every record, 3 repeats
    python benchmarks/bench_diagnosis_time.py --records nrel-ring,paper-swing --repeats 5
    python benchmarks/bench_diagnosis_time.py --records paper-planet --profile paper-planet

Records (tacholess, 20 dB white noise on both currents relative to each one's ripple above 1 Hz,
as in bench_diagnosis.py): the paper rig at constant speed, healthy, a 3 µm sun spall and a 25 µm
planet spall; the paper rig with its set point swinging ±8 % (two sines at 0.03-0.1 Hz), a 25 µm
ring spall; nrel-5mw at constant torque, a 30 µm ring spall (the slowest case of the session-7
accuracy runs: the ring's 0.6 Hz family makes every model run 66 s, and the rectangular
stiffness wave's tooth-pair changes set the solver's steps); nrel-5mw with its rotor torque
swinging ±15 %, healthy and a 30 µm ring spall.

Each repeat runs, per record, the baseline (the simulation of that record: the same
configuration, inputs, duration and sample rate) and one diagnosis. Reported per record: the
maximum and median wall time and CPU time (``time.process_time``: all threads) of the diagnosis,
the baseline's median wall and CPU time, and the ratios diagnosis / baseline (max wall over median
baseline wall, max CPU over median baseline CPU). On a machine shared with other jobs the wall
time measures them too; the CPU time and the ratios are the figures to compare between runs (the
CPU time also grows under load, where two hyperthreads share a core: compare ratios). ``--profile
NAME`` prints the cumulative cProfile of one more diagnosis of that record (timer: the process's
CPU time, all threads; the model runs' threads show as waits on their futures).
"""

from __future__ import annotations

import argparse
import statistics
import time
import warnings

import numpy as np

warnings.simplefilter("ignore")

from epicycle import load_preset, simulate  # noqa: E402
from epicycle.config import Spall  # noqa: E402
from epicycle.diagnosis import diagnose  # noqa: E402
from epicycle.diagnosis.swing import swing_inputs, swing_profile  # noqa: E402
from epicycle.io import Recording  # noqa: E402

# name: (preset, defect, peak swing of the set point or input torque)
RECORDS = {
    "paper-healthy": ("paper", None, 0.0),
    "paper-sun": ("paper", Spall(gear="sun", tooth=3, depth=3e-6), 0.0),
    "paper-planet": ("paper", Spall(gear="planet", planet=2, tooth=5, depth=25e-6), 0.0),
    "paper-swing-ring": ("paper", Spall(gear="ring", tooth=7, depth=25e-6), 0.08),
    "nrel-ring": ("nrel-5mw", Spall(gear="ring", tooth=7, depth=30e-6), 0.0),
    "nrel-swing-healthy": ("nrel-5mw", None, 0.15),
    "nrel-swing-ring": ("nrel-5mw", Spall(gear="ring", tooth=7, depth=30e-6), 0.15),
}


def ripple_rms(x: np.ndarray, fs: float) -> float:
    """RMS of a current above 1 Hz (the ripple the SNR refers to, as bench_diagnosis.py)."""
    from scipy.signal import butter, sosfiltfilt

    return float(np.std(sosfiltfilt(butter(4, 1.0, "highpass", fs=fs, output="sos"), x)))


class Case:
    """One record: its configuration and inputs (the baseline re-simulates them), the record, and
    the configuration the diagnosis is given (the preset)."""

    def __init__(self, name: str, duration: float, fs: float, seed: int) -> None:
        preset, defect, swing = RECORDS[name]
        self.base = load_preset(preset, {"solver.initial_state": "operating_point"})
        cfg, self.inputs = self.base, None
        if swing:
            t, factor = swing_profile(np.random.default_rng(seed), duration, swing, centred=False)
            cfg, self.inputs = swing_inputs(self.base, t, factor)
        self.config = cfg if defect is None else cfg.with_defects(defect)
        self.duration, self.fs = duration, fs
        res = self.simulate()
        rng = np.random.default_rng(seed + 1)
        names = [k for k in ("motor_current", "generator_current") if np.ptp(res[k]) > 0]
        ch = {k: res[k] + rng.normal(scale=ripple_rms(res[k], res.fs) / 10, size=res[k].size) for k in names}
        self.record = Recording(name, res.fs, ch)

    def simulate(self):
        return simulate(self.config, self.duration, self.fs, inputs=self.inputs)


def timed(fn):
    t0, c0 = time.perf_counter(), time.process_time()
    out = fn()
    return time.perf_counter() - t0, time.process_time() - c0, out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--duration", type=float, default=60.0)
    ap.add_argument("--fs", type=float, default=10_000.0)
    ap.add_argument("--records", default=",".join(RECORDS), help="comma-separated: " + ", ".join(RECORDS))
    ap.add_argument("--seed", type=int, default=7)
    ap.add_argument("--profile", default=None, choices=sorted(RECORDS))
    args = ap.parse_args()
    names = args.records.split(",")
    unknown = [n for n in names if n not in RECORDS]
    if unknown:
        ap.error(f"unknown record {unknown[0]!r} (choose from {', '.join(RECORDS)})")
    cases = {name: Case(name, args.duration, args.fs, args.seed) for name in names}
    warm = {case.base.name: case for case in cases.values()}
    for case in warm.values():  # the kernels' caches and the lazy imports loaded once per preset
        diagnose(case.record, case.base)
    walls: dict[str, list[float]] = {k: [] for k in cases}
    cpus: dict[str, list[float]] = {k: [] for k in cases}
    plain: dict[str, list[tuple[float, float]]] = {k: [] for k in cases}
    for r in range(args.repeats):
        for name, case in cases.items():
            sim_wall, sim_cpu, _ = timed(case.simulate)
            plain[name].append((sim_wall, sim_cpu))
            wall, cpu, res = timed(lambda case=case: diagnose(case.record, case.base))
            walls[name].append(wall)
            cpus[name].append(cpu)
            where = res.location or ("none" if res.status == "diagnosed" else "refused")
            size = f"{res.severity * 1e6:6.2f} µm" if res.severity else "    -    "
            print(
                f"repeat {r}: {name:18s} {where:6s} {size}  wall {wall:5.2f} s, CPU {cpu:5.2f} s"
                f"  (simulation: wall {sim_wall:5.2f} s, CPU {sim_cpu:5.2f} s)",
                flush=True,
            )
    print(f"\n{args.duration:g} s records at {args.fs:g} Hz, {args.repeats} repeats", end="")
    print("; baseline: simulating the same record")
    print(
        f"{'record':18s} {'wall max':>8s} {'median':>7s} {'CPU max':>8s} {'median':>7s}   "
        f"{'sim wall':>8s} {'sim CPU':>8s}   {'wall ratio':>10s} {'CPU ratio':>9s}"
    )
    worst = (0.0, 0.0)
    for name in cases:
        sim_wall = statistics.median(w for w, _ in plain[name])
        sim_cpu = statistics.median(c for _, c in plain[name])
        wmax, cmax = max(walls[name]), max(cpus[name])
        print(
            f"{name:18s} {wmax:8.2f} {statistics.median(walls[name]):7.2f} {cmax:8.2f} "
            f"{statistics.median(cpus[name]):7.2f}   {sim_wall:8.2f} {sim_cpu:8.2f}   "
            f"{wmax / sim_wall:10.2f} {cmax / sim_cpu:9.2f}"
        )
        worst = max(worst, (wmax, cmax))
    print(f"maximum wall time over all: {worst[0]:.2f} s (target ≤ 5 s on 2 quiet cores), CPU {worst[1]:.2f}")
    if args.profile:
        import cProfile
        import pstats

        if args.profile not in cases:
            cases[args.profile] = Case(args.profile, args.duration, args.fs, args.seed)
        case = cases[args.profile]
        prof = cProfile.Profile(time.process_time)
        prof.runcall(diagnose, case.record, case.base)
        pstats.Stats(prof).sort_stats("cumulative").print_stats(30)


if __name__ == "__main__":
    main()
