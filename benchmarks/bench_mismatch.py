"""Diagnosis on machines that differ from their model, and on coloured noise and foreign tones.

    python benchmarks/bench_mismatch.py --mismatch --cases 40 --healthy 40   # machine ≠ config
    python benchmarks/bench_mismatch.py --cases 0 --healthy 20 --noise-draws 10 --noise resonance
    python benchmarks/bench_mismatch.py --cases 0 --healthy 20 --noise-draws 10 --tones 6

(The constant- and varying-speed benchmark without mismatch is bench_diagnosis.py; this one keeps
its constant-speed cases and options.)

Held-out cases use seeds 10 000 and up, which no test or tuning uses: random location (sun,
planet, ring), tooth and planet, spall depth log-uniform in a range above the detection limit that
`epicycle study detectability` measures for this preset, input speed uniform within ±10 % of
nominal, noise at 20 dB SNR (relative to each current's ripple RMS). Reported: gear-type
localisation rate, share of severities within ±25 %, false alarms on healthy cases, and the median
wall time of one diagnosis (severity fit included) against the time to simulate the record. With
--vibration the records also carry the ring transducer's vibration (20 dB) and the carrier angle,
and the located planet cases report whether the planet was named right, wrong, or not at all.

Model mismatch (--mismatch, benchmarks/mismatch.py): each record comes from a machine drawn around
the preset (mesh stiffness ±20 %, stiffness variation ±30 %, damping ×0.5–2, contact ratios ±0.1,
the other stiffness wave half the time) with a defect of a drawn shape (a raised-cosine spall of
6–16°, a half-sine pit, a flat-bottomed spall, a root crack) whose TE area is that of a 10° spall
of the drawn depth; the diagnosis is given the preset. The severity is the depth of the
equivalent 10° raised-cosine spall: its truth is that spall's depth giving, in the *real* machine
without noise, the real defect's excess power (fitted here). The TE area's truth is the defect's
(:func:`mismatch.te_area`). Reported: localisation, severity within ±35 %, the 95 % intervals'
coverage and median relative width (hi − lo)/estimate, the same for the TE area, false alarms.

Noise (--noise): white, pink (1/f), red (1/f²) or resonance (white plus a 15 dB resonance 3 Hz
wide at 0.95·f_mesh); --tones K adds K machine tones the model lacks (random frequencies in the
analysed band, at least 0.3 Hz from every family line and mesh harmonic, amplitudes 0.02–0.3 of
the noise σ); --noise-draws K analyses K noise draws of each healthy simulation (false-alarm rates
on many records for the price of few simulations). --baselines K gives each diagnosis K healthy
baselines of its machine (other noise draws of the same run: the same speed, so one operating
cell; a defect record's baselines carry its defect, so use it with --cases 0) and the null from
them (diagnosis/baselines.py); the cases stay those drawn without it. Each healthy record's line
gives its statistics over their thresholds per location and the drawn machine's mesh parameters
against the config's (which gear alarms, at which ratio, on which machine).
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

warnings.simplefilter("ignore")
sys.path.insert(0, str(Path(__file__).resolve().parent))

from mismatch import SHAPES, mismatched_defect, perturbed_config, te_area  # noqa: E402

from epicycle import load_preset, simulate  # noqa: E402
from epicycle.config import Spall, parse_override  # noqa: E402
from epicycle.diagnosis import DiagnosisSettings, analyse, diagnose  # noqa: E402
from epicycle.diagnosis.angle import angle_frame  # noqa: E402
from epicycle.diagnosis.lines import DEFECT_FREQUENCY, LOCATIONS, line_families  # noqa: E402
from epicycle.diagnosis.model import equivalent_spall, simulated_recording  # noqa: E402
from epicycle.diagnosis.severity import config_at_speed, fit_size  # noqa: E402
from epicycle.diagnosis.uncertainty import (  # noqa: E402
    REFERENCE_WIDTH_DEG,
    base_pitch,
    sized_excess,
    spall_area,
)
from epicycle.gears.kinematics import fault_frequencies  # noqa: E402
from epicycle.io import Recording  # noqa: E402

# depth ranges (m) above the 20 dB detection limits of `epicycle study detectability --preset paper`
# (1.9 µm sun, 17 µm planet and ring for 14 s records; 60 s records resolve about 2× smaller)
RANGES = {"sun": (2e-6, 6e-6), "planet": (16e-6, 40e-6), "ring": (16e-6, 40e-6)}
CHANNELS = ("motor_current", "generator_current")


def coloured(rng: np.random.Generator, n: int, fs: float, kind: str, f_mesh: float) -> np.ndarray:
    """Unit-variance Gaussian noise of spectrum ``kind`` (white, pink, red, resonance)."""
    white = rng.normal(size=n)
    if kind == "white":
        return white
    f = np.fft.rfftfreq(n, 1 / fs)
    f0 = 0.1  # the slopes flatten below 0.1 Hz
    gain = {
        "pink": 1 / np.sqrt(np.maximum(f, f0)),
        "red": 1 / np.maximum(f, f0),
        "resonance": np.sqrt(1 + 10**1.5 / (1 + ((f - 0.95 * f_mesh) / 1.5) ** 2)),
    }[kind]
    x = np.fft.irfft(np.fft.rfft(white) * gain, n)
    return x / np.std(x)


def machine_tones(rng, n_tones: int, t: np.ndarray, sigma: float, config, carrier_hz: float, band: float):
    """``n_tones`` sinusoids at random frequencies in (2 Hz, band) at least 0.3 Hz from every family
    line and mesh harmonic of ``config`` at ``carrier_hz``."""
    fams, ff = line_families(config, carrier_hz, 4 * band, 0.01, DiagnosisSettings())
    marks = np.concatenate([*fams.values(), [h * ff["mesh"] for h in range(1, 8)]])
    out = np.zeros_like(t)
    placed = 0
    while placed < n_tones:
        f = rng.uniform(2.0, band)
        if np.min(np.abs(marks - f)) < 0.3:
            continue
        amp = sigma * np.exp(rng.uniform(np.log(0.02), np.log(0.3)))
        out += amp * np.sin(2 * np.pi * f * t + rng.uniform(0, 2 * np.pi))
        placed += 1
    return out


def draw_defect(rng, base, machine, loc: str, mismatch: bool, folder):
    """A defect on ``loc`` and its truth: a 10° spall, or with ``mismatch`` a drawn shape whose TE
    area is that of a 10° spall of the drawn depth (a crack's loss capped at 0.6)."""
    gs = base.gear_set
    depth = float(np.exp(rng.uniform(*np.log(RANGES[loc]))))
    z = {"sun": gs.sun_teeth, "planet": gs.planet_teeth, "ring": gs.ring_teeth}[loc]
    if not mismatch:  # the draws in the order of the original benchmark (the same held-out cases)
        tooth = int(rng.integers(1, z + 1))
        planet = int(rng.integers(1, gs.n_planets + 1)) if loc == "planet" else None
        on = {"gear": "planet", "planet": planet} if loc == "planet" else {"gear": loc}
        spall = Spall(**on, tooth=tooth, depth=depth)
        return spall, {"loc": loc, "shape": "spall", "depth": depth, "planet": planet}
    planet = int(rng.integers(1, gs.n_planets + 1)) if loc == "planet" else None
    shape = str(rng.choice(SHAPES))
    target = spall_area(depth, REFERENCE_WIDTH_DEG / 360 * z, base_pitch(machine))
    unit = mismatched_defect(loc, 0.5 if shape == "crack" else 1e-6, shape, rng, folder, planet or 1)
    scale = target / te_area(unit, machine)
    if shape == "crack":
        size = min(0.5 * scale, 0.6)
        defect = unit.model_copy(update={"stiffness_loss": size})
    elif shape == "spall":
        size = 1e-6 * scale
        defect = unit.model_copy(update={"depth": size})
    else:
        size = 1e-6 * scale
        defect = unit.model_copy(update={"scale": unit.scale * scale})
    truth = {"loc": loc, "shape": shape, "depth": size, "planet": planet}
    truth["area"] = te_area(defect, machine)
    return defect, truth


def simulate_case(rng, base, defect: bool, args, folder):
    """The simulated (noise-free) run, its machine and the truth."""
    machine = perturbed_config(base, rng)[0] if args.mismatch else base
    machine = machine.with_overrides(
        {"controller.set_point": base.controller.set_point * rng.uniform(0.9, 1.1)}
    )
    truth = None
    if defect:
        loc = str(rng.choice(args.locations.split(",")))
        d, truth = draw_defect(rng, base, machine, loc, args.mismatch, folder)
        machine = machine.with_defects(d)
        truth["defect"] = d
    t0 = time.perf_counter()
    res = simulate(machine, args.duration, args.fs)
    return res, machine, truth, time.perf_counter() - t0


def noisy_record(rng, res, base, args) -> Recording:
    """The record: each current with noise at 20 dB (of ``args.noise`` spectrum) and tones."""
    names = CHANNELS + (("vibration",) if args.vibration else ())
    f_c = float(np.mean(res["carrier_speed"])) / (2 * np.pi)
    f_m = base.gear_set.ring_teeth * f_c
    ch = {}
    for k in names:
        sigma = np.std(res[k]) / 10
        x = res[k] + sigma * coloured(
            rng, res[k].size, res.fs, args.noise if k != "vibration" else "white", f_m
        )
        if args.tones and k != "vibration":
            t = np.arange(res[k].size) / res.fs
            x = x + machine_tones(rng, args.tones, t, sigma, base, f_c, 2.5 * f_m)
        ch[k] = x
    return Recording("held-out", res.fs, ch, res["carrier_angle"] if args.vibration else None)


def equivalent_truth(machine, truth, res, rec) -> float | None:
    """The depth of the 10° spall that gives, in the real ``machine`` and without noise, the excess
    power its real defect gives (the families and speed of the diagnosis ``res``; the floors of the
    severity fit, :func:`epicycle.diagnosis.uncertainty.sized_excess`)."""
    gs = machine.gear_set
    ff = fault_frequencies(gs.sun_teeth, gs.planet_teeth, gs.ring_teeth, gs.n_planets, res.carrier_hz)
    duration = max(40 / min(ff[DEFECT_FREQUENCY[loc]] for loc in LOCATIONS), 2.0)
    fs = min(rec.fs, max(8 * 3 * ff["mesh"], 500.0))
    at_speed = config_at_speed(machine.with_defects(), res.carrier_hz)
    families = {k: np.asarray(v) for k, v in res.families.items()}
    loc = truth["loc"]

    settings = DiagnosisSettings(realizations=1)

    def excess(config) -> float:  # in the carrier-angle domain, as the diagnosis reads (orders)
        r = simulated_recording(config, duration, fs, list(CHANNELS))
        r = angle_frame(machine, settings, r.carrier_angle, r.fs).record(r)
        given = {"thresholds": dict.fromkeys(LOCATIONS, 1.0), "families": families}
        return float(sized_excess(analyse(r, machine, settings, 1.0, **given), loc).sum())

    measured = excess(at_speed.with_defects(truth["defect"]))

    def spall(depth: float) -> float:
        return excess(equivalent_spall(at_speed, loc, depth, truth["planet"] or 1))

    size = fit_size(spall, measured, res.severity or 1e-5, 1.0)
    # one more power-law step (power ∝ depth²): the fit's 2 % stopping rule left well below 1 %
    return None if size is None else size * (measured / spall(size)) ** 0.5


def within(value, truth, tol) -> bool:
    return value is not None and truth is not None and abs(value / truth - 1) <= tol


def covers(interval, truth) -> bool:
    return interval is not None and truth is not None and interval[0] <= truth <= interval[1]


def report_case(i, truth, res, tally, args, machine, rec, seconds, cpu) -> None:
    """Score one defect case into ``tally`` and print its line."""
    ok = res.detected and res.location == truth["loc"]
    tally["located"] += ok
    if ok and truth["loc"] == "planet" and args.vibration:
        right = res.planet == truth["planet"]
        tally["named"]["abstained" if res.planet is None else "right" if right else "wrong"] += 1
    sev = res.severity * 1e6 if res.severity else float("nan")
    line = f"case {i:3d}: {truth['loc']:6s} "
    if not args.mismatch:
        if ok and res.severity is not None:
            err = res.severity / truth["depth"] - 1
            tally["errors"].append(err)
            tally["sized"] += abs(err) <= 0.25
            tally["covered"] += covers(res.severity_interval, truth["depth"])
        line += f"{truth['depth'] * 1e6:6.2f} µm -> {res.location or 'none':6s} {sev:6.2f} µm"
    else:
        eq = equivalent_truth(machine, truth, res, rec) if ok else None
        if ok and res.severity is not None and eq is not None:
            tally["sized"] += within(res.severity, eq, 0.35)
            tally["covered"] += covers(res.severity_interval, eq)
            tally["widths"].append((res.severity_interval[1] - res.severity_interval[0]) / res.severity)
            tally["errors"].append(res.severity / eq - 1)
        area = res.te_area
        if ok and area is not None:
            tally["area_sized"] += within(area, truth["area"], 0.35)
            tally["area_covered"] += covers(res.te_area_interval, truth["area"])
            tally["area_widths"].append((res.te_area_interval[1] - res.te_area_interval[0]) / area)
        eq_txt = f"{eq * 1e6:6.2f}" if eq else "   nan"
        line += (
            f"{truth['shape']:5s} {truth['depth'] * (1 if truth['shape'] == 'crack' else 1e6):7.3g} -> "
            f"{res.location or 'none':6s} eq {eq_txt} µm est {sev:6.2f} µm"
            + (
                f" [{res.severity_interval[0] * 1e6:.2f}, {res.severity_interval[1] * 1e6:.2f}]"
                if res.severity_interval
                else ""
            )
            + f"; area {truth['area'] * 1e9:7.1f} µm·mm -> "
            + (
                f"{area * 1e9:7.1f} [{res.te_area_interval[0] * 1e9:.1f}, "
                f"{res.te_area_interval[1] * 1e9:.1f}]"
                if area
                else "none"
            )
        )
    if truth["loc"] == "planet" and args.vibration:
        line += f", planet {truth['planet']} -> {res.planet or 'none'}"
    print(line + f"  ({seconds:.1f} s, CPU {cpu:.1f} s)", flush=True)


def machine_text(machine, base) -> str:
    """The drawn machine's mesh parameters against the config's (for a false alarm's report)."""
    m, b = machine.mesh, base.mesh
    return (
        f"k_s ×{m.sun_stiffness / b.sun_stiffness:.2f}, k_r ×{m.ring_stiffness / b.ring_stiffness:.2f}, "
        f"variation ×{m.stiffness_variation / b.stiffness_variation:.2f}, "
        f"damping ×{m.damping_ratio / b.damping_ratio:.2f}, eps {m.sun_contact_ratio or 0:.2f}/"
        f"{m.ring_contact_ratio or 0:.2f}, {m.stiffness_model}"
    )


def summary(args, tally, times, cpu, sims, n_healthy) -> None:
    n = args.cases
    print()
    extra = ", with vibration and carrier angle" if args.vibration else ""
    extra += ", model mismatch" if args.mismatch else ""
    extra += f", {args.noise} noise" + (f", {args.tones} machine tones" if args.tones else "")
    print(f"records: {args.duration:g} s at {args.fs:g} Hz, 20 dB SNR, speed ±10 %{extra}")
    if n:
        tol = 35 if args.mismatch else 25
        what = "of the real machine's equivalent 10° spall" if args.mismatch else "of the true depth"
        print(
            f"gear-type localisation: {tally['located']}/{n} = {100 * tally['located'] / n:.1f} %"
            "   (target ≥ 95 %)"
        )
        if tally["errors"]:
            med = 100 * statistics.median(abs(e) for e in tally["errors"])
            print(
                f"severity within ±{tol} % {what}: {tally['sized']}/{n} = {100 * tally['sized'] / n:.1f} %"
                f"   (target ≥ 90 %); median |error| {med:.1f} %"
            )
            print(
                f"95 % interval covers it: {tally['covered']}/{n} = {100 * tally['covered'] / n:.1f} %"
                + (
                    f"; median relative width {100 * statistics.median(tally['widths']):.0f} %"
                    if tally["widths"]
                    else ""
                )
            )
        if args.mismatch and tally["area_widths"]:
            print(
                f"TE area within ±35 %: {tally['area_sized']}/{n} = {100 * tally['area_sized'] / n:.1f} %; "
                f"interval covers it: {tally['area_covered']}/{n} = {100 * tally['area_covered'] / n:.1f} %; "
                f"median relative width {100 * statistics.median(tally['area_widths']):.0f} %"
            )
    if sum(tally["named"].values()):
        nm = tally["named"]
        print(
            f"planet named (located planet cases): right {nm['right']}, wrong {nm['wrong']}, "
            f"abstained {nm['abstained']}"
        )
    if n_healthy:
        a = tally["alarms"]
        print(
            f"false alarms (healthy): {a}/{n_healthy} = {100 * a / n_healthy:.1f} %   (target ≤ 2 %; "
            f"designed false-alarm rate 1 %)"
        )
    print(
        f"diagnosis wall time: median {statistics.median(times):.1f} s, max {max(times):.1f} s "
        f"(target ≤ 5 s); CPU time median {statistics.median(cpu):.1f} s, max {max(cpu):.1f} s; "
        f"simulating the record took {statistics.median(sims):.1f} s "
        f"(ratio {statistics.median(times) / statistics.median(sims):.1f}×)"
    )
    sys.stdout.flush()


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--cases", type=int, default=24, help="defect cases")
    ap.add_argument("--healthy", type=int, default=72, help="healthy cases (false alarms are rare)")
    ap.add_argument("--duration", type=float, default=60.0)
    ap.add_argument("--fs", type=float, default=10_000.0)
    ap.add_argument("--locations", default="sun,planet,ring", help="defect locations to draw from")
    ap.add_argument(
        "--vibration", action="store_true", help="add the ring transducer's vibration and the carrier angle"
    )
    ap.add_argument(
        "--set", action="append", default=[], metavar="FIELD=VALUE", help="override the paper preset"
    )
    ap.add_argument(
        "--mismatch", action="store_true", help="records from machines that differ from the config"
    )
    ap.add_argument("--noise", choices=("white", "pink", "red", "resonance"), default="white")
    ap.add_argument("--tones", type=int, default=0, help="machine tones the model lacks, per current")
    ap.add_argument("--noise-draws", type=int, default=1, help="noise draws per healthy simulation")
    ap.add_argument(
        "--baselines",
        type=int,
        default=0,
        help="healthy baselines per record (other noise draws of the same machine's run, own seeds): "
        "the null from them (diagnosis/baselines.py)",
    )
    ap.add_argument("--seed", type=int, default=10_000, help="seed of the draws (held-out: ≥ 10 000)")
    args = ap.parse_args()
    overrides = dict(parse_override(item) for item in args.set)  # typed, as the CLI's --set
    base = load_preset("paper", {"solver.initial_state": "operating_point", **overrides})
    rng = np.random.default_rng(args.seed)
    tally = {
        "located": 0,
        "sized": 0,
        "covered": 0,
        "alarms": 0,
        "area_sized": 0,
        "area_covered": 0,
        "errors": [],
        "widths": [],
        "area_widths": [],
        "named": {"right": 0, "wrong": 0, "abstained": 0},
    }
    times, cpu, sims = [], [], []
    kinds = [True] * args.cases + [False] * args.healthy
    rng.shuffle(kinds)
    folder = tempfile.mkdtemp(prefix="bench-diagnosis-")
    n_healthy = 0
    for i, defect in enumerate(kinds):
        run, machine, truth, sim_time = simulate_case(rng, base, defect, args, folder)
        sims.append(sim_time)
        for _ in range(1 if defect else args.noise_draws):
            rec = noisy_record(rng, run, base, args)
            own = np.random.default_rng(20_000 + i)  # the baselines leave the cases' draws as they were
            bases = [noisy_record(own, run, base, args) for _ in range(args.baselines)]
            t0, c0 = time.perf_counter(), time.process_time()
            res = diagnose(rec, base, baselines=bases)
            times.append(time.perf_counter() - t0)
            cpu.append(time.process_time() - c0)
            if defect:
                report_case(i, truth, res, tally, args, machine, rec, times[-1], cpu[-1])
            else:
                n_healthy += 1
                tally["alarms"] += res.detected
                verdict = "ALARM " + res.location if res.detected else "ok"
                took = f"({times[-1]:.1f} s, CPU {cpu[-1]:.1f} s)"
                ratios = " ".join(f"{k} {res.statistics[k] / res.thresholds[k]:.2f}" for k in LOCATIONS)
                drawn = machine_text(machine, base)
                print(f"case {i:3d}: healthy -> {verdict}  T/threshold {ratios}; {drawn}  {took}", flush=True)
    summary(args, tally, times, cpu, sims, n_healthy)


if __name__ == "__main__":
    main()
