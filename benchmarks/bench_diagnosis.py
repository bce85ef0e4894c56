"""Diagnosis speed and accuracy on held-out simulated cases.

    python benchmarks/bench_diagnosis.py            # 24 defect + 72 healthy cases, 60 s at 10 kHz
    python benchmarks/bench_diagnosis.py --cases 6  # quicker
    python benchmarks/bench_diagnosis.py --preset nrel-5mw --variation 0.25   # rotor torque ±25 %
    python benchmarks/bench_diagnosis.py --variation 0.08 --tacho   # set point ±8 %, with a tacho
    python benchmarks/bench_diagnosis.py --vibration --locations planet --cases 24 --healthy 24 --duration 30
    python benchmarks/bench_diagnosis.py --set gear_set.planet_teeth=33 --set gear_set.ring_teeth=84 \
        --set gear_set.strict=false --cases 24 --healthy 24   # N divides Z_p: shared lines
    python benchmarks/bench_diagnosis.py --tacho --locations planet --flanks sun,ring,both \
        --planet-um 5,40 --set gear_set.sun_teeth=19 --set gear_set.planet_teeth=17 \
        --set gear_set.ring_teeth=56 --set gear_set.strict=false --cases 24 --healthy 0

Held-out cases use seeds 10 000 and up, which no test or tuning uses: random location (sun,
planet, ring), tooth and planet, spall depth log-uniform in a range above the detection limit that
`epicycle study detectability` measures for this preset, input speed uniform within ±10 % of
nominal, white noise at 20 dB SNR (relative to each current's ripple RMS). Reported: gear-type
localisation rate, share of severities within ±25 %, false alarms on healthy cases, and the median
wall time of one diagnosis (severity fit included) against the time to simulate the record. With
--vibration the records also carry the ring transducer's vibration (20 dB) and the carrier angle,
and the located planet cases report whether the planet was named right, wrong, or not at all.
With --tacho and no vibration the planet is named from the currents' mesh phase, which needs
planets whose meshes are not in phase (the paper's 18/87 teeth are: use --set to change the tooth
counts); --flanks draws the damaged flank of a planet pit, --planet-um the planet pits' depths.
With --speed-channel the angle given is integrated from the carrier speed instead (zero at the
first sample, as `epicycle diagnose --speed-column` reads it): no fixed zero, so no planet may be
named (the "wrong" count must stay 0).
With --mismatch the run is benchmarks/bench_mismatch.py's (the same options: machines drawn around
the preset, defects of other shapes, interval coverage and width; `--cases 30 --healthy 0`).
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
import warnings
from pathlib import Path

import numpy as np

warnings.simplefilter("ignore")

from epicycle import load_preset, simulate  # noqa: E402
from epicycle.config import Spall, parse_override  # noqa: E402
from epicycle.diagnosis import diagnose  # noqa: E402
from epicycle.diagnosis.angle import tracking_hz  # noqa: E402
from epicycle.diagnosis.swing import carrier_swing, swing_inputs, swing_profile  # noqa: E402
from epicycle.io import Recording  # noqa: E402

# depth ranges (m) above the 20 dB detection limits of `epicycle study detectability --preset paper`
# (1.9 µm sun, 17 µm planet and ring for 14 s records; 60 s records resolve about 2× smaller)
RANGES = {
    "paper": {"sun": (2e-6, 6e-6), "planet": (16e-6, 40e-6), "ring": (16e-6, 40e-6)},
    # nrel-5mw: 20 µm spalls on the sun and planet 2 are found and sized at constant speed (issue 11)
    "nrel-5mw": {"sun": (20e-6, 60e-6), "planet": (20e-6, 60e-6), "ring": (20e-6, 60e-6)},
}


def profile(rng: np.random.Generator, duration: float, variation: float):
    """A slow operating swing: two sines at 0.03–0.1 Hz with random phases, peak ±variation."""
    return swing_profile(rng, duration, variation, centred=False)


def operating(rng: np.random.Generator, base, duration: float, variation: float):
    """The case's configuration and inputs: mean speed (or torque) within ±10 % of nominal and,
    with ``variation``, a swing of the speed-controller's set point or of the input torque."""
    level = rng.uniform(0.9, 1.1)
    if not variation:
        key = "controller.set_point" if base.controller.enabled else "motor.torque"
        value = base.controller.set_point if base.controller.enabled else base.motor.torque
        return base.with_overrides({key: value * level}), None
    t, s = profile(rng, duration, variation)
    return swing_inputs(base, t, level * s)


def ripple_rms(x: np.ndarray, fs: float) -> float:
    """RMS of the current about its slowly varying operating point (above 1 Hz): the ripple the
    SNR refers to (at constant speed, the AC RMS)."""
    from scipy.signal import butter, sosfiltfilt

    return float(np.std(sosfiltfilt(butter(4, 1.0, "highpass", fs=fs, output="sos"), x)))


def case(
    rng, base, ranges, defect: bool, duration, fs, locations, vibration, variation, tacho, flanks,
    speed_channel=False,
):  # fmt: skip
    cfg, inputs = operating(rng, base, duration, variation)
    truth = None
    if defect:
        loc = str(rng.choice(locations))
        depth = float(np.exp(rng.uniform(*np.log(ranges[loc]))))
        gs = base.gear_set
        z = {"sun": gs.sun_teeth, "planet": gs.planet_teeth, "ring": gs.ring_teeth}[loc]
        tooth = int(rng.integers(1, z + 1))
        if loc == "planet":
            flank = flanks[0] if len(flanks) == 1 else str(rng.choice(flanks))  # one flank: no draw
            spall = Spall(
                gear="planet", planet=int(rng.integers(1, 4)), tooth=tooth, depth=depth, flank=flank
            )
        else:
            spall = Spall(gear=loc, tooth=tooth, depth=depth)
        cfg = cfg.with_defects(spall)
        truth = (loc, depth, spall.planet, spall.flank)
    t0 = time.perf_counter()
    res = simulate(cfg, duration, fs, inputs=inputs)
    sim_time = time.perf_counter() - t0
    names = [k for k in ("motor_current", "generator_current") if np.ptp(res[k]) > 0]
    names += ["vibration"] if vibration else []
    ch = {k: res[k] + rng.normal(scale=ripple_rms(res[k], res.fs) / 10, size=res[k].size) for k in names}
    angle = res["carrier_angle"] if vibration or tacho else None
    if angle is not None and speed_channel:  # the zero moves to the first sample
        from epicycle.signal.orders import angle_from_speed

        angle = angle_from_speed(res["carrier_speed"], res.fs)
    swing = carrier_swing(
        res["carrier_angle"], res.fs, tracking_hz(base, float(np.mean(res["carrier_speed"])) / (2 * np.pi))
    )
    source = "speed channel" if speed_channel else "angle channel"
    return Recording("held-out", res.fs, ch, angle, source), truth, sim_time, swing


def main() -> None:
    if "--mismatch" in sys.argv[1:]:  # machines that differ from their config: bench_mismatch.py
        sys.path.insert(0, str(Path(__file__).resolve().parent))
        import bench_mismatch

        bench_mismatch.main()
        return
    ap = argparse.ArgumentParser()
    ap.add_argument("--cases", type=int, default=24, help="defect cases")
    ap.add_argument("--healthy", type=int, default=72, help="healthy cases (false alarms are rare)")
    ap.add_argument("--duration", type=float, default=60.0)
    ap.add_argument("--fs", type=float, default=10_000.0)
    ap.add_argument("--locations", default="sun,planet,ring", help="defect locations to draw from")
    ap.add_argument(
        "--vibration",
        action="store_true",
        help="add the ring transducer's vibration channel and the carrier angle (planet identification)",
    )
    ap.add_argument("--preset", default="paper", choices=sorted(RANGES))
    ap.add_argument(
        "--variation",
        type=float,
        default=0.0,
        help="peak relative swing of the set point (speed-controlled rig) or of the input torque "
        "(torque drive) within each record, two sines at 0.03-0.1 Hz",
    )
    ap.add_argument("--tacho", action="store_true", help="give the diagnosis the carrier angle")
    ap.add_argument(
        "--speed-channel",
        action="store_true",
        help="with --tacho or --vibration: the angle integrated from the carrier speed (no fixed zero)",
    )
    ap.add_argument("--seed", type=int, default=10_000, help="first seed of the held-out draws")
    ap.add_argument("--flanks", default="sun", help="flanks a planet pit is drawn on (sun, ring, both)")
    ap.add_argument("--planet-um", default=None, help="planet pit depth range, µm (MIN,MAX)")
    ap.add_argument(
        "--depth-um",
        action="append",
        default=[],
        metavar="LOC=MIN,MAX",
        help="depth range of one location's spalls, µm (e.g. ring=50,150); repeatable",
    )
    ap.add_argument(
        "--set", action="append", default=[], metavar="FIELD=VALUE", help="override the paper preset"
    )
    args = ap.parse_args()
    locations = args.locations.split(",")
    overrides = dict(parse_override(item) for item in args.set)  # typed, as the CLI's --set
    base = load_preset(args.preset, {"solver.initial_state": "operating_point", **overrides})
    ranges = dict(RANGES[args.preset])
    if args.planet_um:
        ranges["planet"] = tuple(float(x) * 1e-6 for x in args.planet_um.split(","))
    for item in args.depth_um:
        loc, span = item.split("=", 1)
        ranges[loc] = tuple(float(x) * 1e-6 for x in span.split(","))
    rng = np.random.default_rng(args.seed)
    located = sized = alarms = 0
    named = {"right": 0, "wrong": 0, "abstained": 0}
    times, cpus, sims, errors, swings = [], [], [], [], []
    kinds = [True] * args.cases + [False] * args.healthy
    rng.shuffle(kinds)
    for i, defect in enumerate(kinds):
        rec, truth, sim_time, swing = case(
            rng,
            base,
            ranges,
            defect,
            args.duration,
            args.fs,
            locations,
            args.vibration,
            args.variation,
            args.tacho,
            args.flanks.split(","),
            args.speed_channel,
        )
        swings.append(swing)
        t0, c0 = time.perf_counter(), time.process_time()
        res = diagnose(rec, base)
        times.append(time.perf_counter() - t0)
        cpus.append(time.process_time() - c0)  # all threads: the share of the 2 cores it used
        sims.append(sim_time)
        if defect:
            ok = res.detected and res.location == truth[0]
            located += ok
            if ok and truth[0] == "planet":
                right = res.planet == truth[2]
                named["abstained" if res.planet is None else "right" if right else "wrong"] += 1
            if ok and res.severity is not None:
                err = res.severity / truth[1] - 1
                errors.append(err)
                sized += abs(err) <= 0.25
            print(
                f"case {i:3d}: {truth[0]:6s} {truth[1] * 1e6:6.2f} µm -> "
                f"{res.location or 'none':6s} {res.severity * 1e6 if res.severity else float('nan'):6.2f} µm"
                + (
                    f", planet {truth[2]} ({truth[3]}) -> {res.planet or 'none'}"
                    if truth[0] == "planet"
                    else ""
                )
                + f"  ({times[-1]:.1f} s, CPU {cpus[-1]:.1f} s)",
                flush=True,
            )
        else:
            alarms += res.detected
            print(
                f"case {i:3d}: healthy -> {'ALARM ' + res.location if res.detected else 'ok'}"
                f"  ({times[-1]:.1f} s, CPU {cpus[-1]:.1f} s)",
                flush=True,
            )
    n, nh = args.cases, args.healthy
    print()
    extra = ", with vibration and carrier angle" if args.vibration else ""
    print(
        f"records: {args.preset}, {args.duration:g} s at {args.fs:g} Hz, "
        "20 dB SNR (to the ripple above 1 Hz), "
        f"mean speed ±10 %, within-record carrier swing ±{100 * min(swings):.1f}–{100 * max(swings):.1f} %"
        f"{extra}{', tacho' if args.tacho else ', tacholess' if not args.vibration else ''}"
        f"{' (angle from the speed channel)' if args.speed_channel else ''}"
    )
    if n:  # (healthy records only: no localisation to report)
        print(f"gear-type localisation: {located}/{n} = {100 * located / n:.1f} %   (target ≥ 95 %)")
    print(
        f"severity within ±25 %:  {sized}/{n} = {100 * sized / n:.1f} %   (target ≥ 90 %); "
        f"median |error| {100 * statistics.median(abs(e) for e in errors):.1f} %"
        if errors
        else ""
    )
    if sum(named.values()):
        print(
            f"planet named (located planet cases): right {named['right']}, wrong {named['wrong']}, "
            f"abstained {named['abstained']}"
        )
    if nh:
        print(
            f"false alarms (healthy): {alarms}/{nh} = {100 * alarms / nh:.1f} %   (target ≤ 2 %; "
            "designed false-alarm rate 1 %)"
        )
    print(
        f"diagnosis wall time: median {statistics.median(times):.1f} s, max {max(times):.1f} s "
        f"(target ≤ 5 s max); CPU (all threads) median {statistics.median(cpus):.1f} s, "
        f"max {max(cpus):.1f} s; "
        f"simulating the record took {statistics.median(sims):.1f} s "
        f"(ratio {statistics.median(times) / statistics.median(sims):.1f}×)"
    )
    sys.stdout.flush()


if __name__ == "__main__":
    main()
