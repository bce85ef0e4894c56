"""The white null's calibration on the paper rig's own families, and what a healthy alarm is made of.

    python benchmarks/bench_null.py --records 20000 --draws 10     # false-alarm rates on white noise
    python benchmarks/bench_null.py --swap 10000,36,1,32,0         # one bench_mismatch record's alarm

Rates: a healthy paper-rig record (60 s at 10 kHz, 20 dB, set point × ``--speed``) is diagnosed
once for its families and its angle-domain length (both depend on the speed: the length is
quantised to whole, FFT-friendly mesh periods); ``--records`` white-noise records of that length
(2 channels) give the statistics under "no defect", and the thresholds of ``--draws`` Monte Carlo
draws (``DiagnosisSettings.seed``) are applied to them: the rate per location (designed α/3 =
0.33 %) and per record (any location, designed α = 1 %), for the diagnosis's null and for a gamma
law fitted by moments to the Monte Carlo's 200 sums (the null before session 9; reached here
through the tone null's path with no tone of any power, which fits the gamma on white noise).

Swap (``--swap SEED,HEALTHY,NOISE_DRAWS,CASE,DRAW``): the record ``DRAW`` of healthy case
``CASE`` of ``bench_mismatch.py --mismatch --cases 0 --healthy HEALTHY --noise-draws NOISE_DRAWS
--seed SEED`` is rebuilt (the draws replayed without simulating the other cases) and diagnosed;
then its noise is read on the machine's currents, on the config's own machine at the same set
point (the noise scaled to its 20 dB), and alone (the currents' means only), all resampled with
the simulated carrier angle, at the diagnosis's families and thresholds. When the three agree the
alarm is the noise's, not the machine's.
"""

from __future__ import annotations

import argparse
import sys
import warnings
from pathlib import Path
from types import SimpleNamespace

import numpy as np

warnings.simplefilter("ignore")
sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_mismatch import noisy_record  # noqa: E402
from mismatch import perturbed_config  # noqa: E402

from epicycle import load_preset, simulate  # noqa: E402
from epicycle.diagnosis import DiagnosisSettings, analyse, diagnose  # noqa: E402
from epicycle.diagnosis.angle import angle_frame, to_angle_domain  # noqa: E402
from epicycle.diagnosis.lines import LOCATIONS, exclusive_lines, guard_mask  # noqa: E402
from epicycle.diagnosis.thresholds import null_statistics, null_thresholds  # noqa: E402
from epicycle.io import Recording  # noqa: E402

DURATION, FS = 60.0, 10_000.0
NOISE = SimpleNamespace(vibration=False, noise="white", tones=0)  # bench_mismatch's record options


def record_frame(base, speed: float, rng):
    """A healthy record's families (orders), angle-domain length and rate, and its frequencies."""
    machine = base.with_overrides({"controller.set_point": base.controller.set_point * speed})
    rec = noisy_record(rng, simulate(machine, DURATION, FS), base, NOISE)
    res = diagnose(rec, base)
    settings = DiagnosisSettings()
    in_angle, _, _ = to_angle_domain(rec, base, settings, res.carrier_hz)
    families = {k: np.asarray(v) for k, v in res.families.items()}
    ones = dict.fromkeys(LOCATIONS, 1.0)
    a = analyse(in_angle, base, settings, 1.0, thresholds=ones, families=families, indicators=False)
    return families, a.n, a.rate, a.frequencies


def rates(args, base) -> None:
    families, n, rate, ff = record_frame(base, args.speed, np.random.default_rng(args.seed))
    masks = exclusive_lines(base, families, ff["mesh"], rate / n)
    whole = {loc: np.ones(v.size, dtype=bool) for loc, v in families.items()}
    guard = guard_mask(np.fft.rfftfreq(n, 1 / rate), families, ff, rate / n)
    rng = np.random.default_rng(args.seed + 1)
    stats = {loc: [] for loc in LOCATIONS}
    for start in range(0, args.records, 25):
        w, _ = null_statistics(
            rng.normal(size=(min(25, args.records - start), 2, n)), rate, families, guard, whole
        )
        for loc in LOCATIONS:
            stats[loc].append(w[loc])
    stats = {loc: np.concatenate(v) for loc, v in stats.items()}
    print(
        f"families of a {args.speed:g}× set-point record: {n} samples at {rate:g} per revolution; "
        f"{args.records} white-noise records of 2 channels; designed 0.33 % per location, 1 % per record"
    )
    no_tone = (np.array([1.0]), np.zeros((1, 2, 1)))  # the gamma fit's path on white noise
    for name, tones in (("pooled null (the diagnosis's)", None), ("gamma fit to 200 sums (before)", no_tone)):
        per, anyloc = [], []
        for seed in range(args.draws):
            thr, _ = null_thresholds(
                n, rate, families, ff, rate / n, 2, DiagnosisSettings(seed=seed), masks, tones=tones
            )
            hit = np.zeros(args.records, dtype=bool)
            for loc in LOCATIONS:
                hit |= stats[loc] > thr[loc]
            per.append([100 * np.mean(stats[loc] > thr[loc]) for loc in LOCATIONS])
            anyloc.append(100 * hit.mean())
        per = np.array(per)
        print(
            f"{name}: per location (sun, planet, ring) mean {np.round(per.mean(axis=0), 3).tolist()} %, "
            f"draws {np.round(per.min(axis=0), 2).tolist()}–{np.round(per.max(axis=0), 2).tolist()} %; "
            f"per record mean {np.mean(anyloc):.3f} %, draws {min(anyloc):.2f}–{max(anyloc):.2f} %"
        )


def replayed(base, seed: int, healthy: int, draws: int, case: int, draw: int):
    """bench_mismatch's machine ``case`` and its record ``draw``, the draws replayed in its order."""
    rng = np.random.default_rng(seed)
    rng.shuffle([False] * healthy)  # the cases' order (all healthy)
    samples = round(DURATION * FS)
    for i in range(case + 1):
        machine = perturbed_config(base, rng)[0]
        machine = machine.with_overrides(
            {"controller.set_point": base.controller.set_point * rng.uniform(0.9, 1.1)}
        )
        if i < case:
            for _ in range(2 * draws):  # two white-noise channels per record
                rng.normal(size=samples)
    run = simulate(machine, DURATION, FS)
    for _ in range(draw + 1):
        rec = noisy_record(rng, run, base, NOISE)
    return machine, run, rec


def swap(args, base) -> None:
    seed, healthy, draws, case, draw = (int(x) for x in args.swap.split(","))
    machine, run, rec = replayed(base, seed, healthy, draws, case, draw)
    res = diagnose(rec, base)
    families = {k: np.asarray(v) for k, v in res.families.items()}
    ratio = {loc: round(res.statistics[loc] / res.thresholds[loc], 3) for loc in LOCATIONS}
    print(f"seed {seed} case {case} draw {draw}: diagnosed {ratio} (detected: {res.detected})")
    noise = {k: rec.channels[k] - run[k] for k in rec.channels}
    own = simulate(base.with_overrides({"controller.set_point": machine.controller.set_point}), DURATION, FS)
    settings, ones = DiagnosisSettings(), dict.fromkeys(LOCATIONS, 1.0)
    frame = angle_frame(base, settings, run["carrier_angle"], rec.fs)
    variants = {
        "the machine's currents + its noise": {k: run[k] + noise[k] for k in noise},
        "the config's machine + the same noise": {
            k: own[k] + noise[k] * np.std(own[k]) / np.std(run[k]) for k in noise
        },
        "the noise alone": {k: np.mean(run[k]) + noise[k] for k in noise},
    }
    for name, channels in variants.items():
        r = frame.record(Recording("swap", rec.fs, channels, None), run["carrier_angle"])
        a = analyse(r, base, settings, 1.0, thresholds=ones, families=families, indicators=False)
        print(
            f"  {name} (true angle): "
            + str({loc: round(a.statistics[loc] / res.thresholds[loc], 3) for loc in LOCATIONS})
        )


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--records", type=int, default=20_000, help="white-noise records")
    ap.add_argument("--draws", type=int, default=10, help="Monte Carlo draws of the thresholds")
    ap.add_argument("--speed", type=float, default=1.0, help="set point relative to the preset's")
    ap.add_argument("--seed", type=int, default=10_000)
    ap.add_argument("--swap", default=None, metavar="SEED,HEALTHY,NOISE_DRAWS,CASE,DRAW")
    args = ap.parse_args()
    base = load_preset("paper", {"solver.initial_state": "operating_point"})
    if args.swap:
        swap(args, base)
    else:
        rates(args, base)


if __name__ == "__main__":
    main()
