"""False alarms of the model's null and of the baselines' null on a machine whose healthy records
carry a line its model does not produce (issue 11 item 2; the full count behind
tests/test_baselines.py).

    python benchmarks/bench_baselines.py                       # 300 healthy + 20 spall records
    python benchmarks/bench_baselines.py --healthy 100 --tone 0.05 --baselines 1
    python benchmarks/bench_baselines.py --noise pink --null-noise record

The machine: the paper rig (20 s at 2 kHz, 20 dB white noise, or pink/red/band-limited), with a
tone locked to the carrier at the sun's lower mesh sideband (order Z_r − N·Z_r/Z_s), amplitude
``--tone`` × the noise σ (±20 % and a random phase from record to record), as an independent
generator would put it there. ``--baselines`` K healthy records of that machine (other noise and
phases) set the baselines' null; the first of them alone is also given as diagnose's
``baseline`` (the lines one measured record carries leave the families: the "one baseline"
null). The thresholds are computed once, on the first record, and applied to ``--healthy``
fresh healthy records and ``--spalls`` records with a sun spall of ``--spall-um`` µm. Designed
false-alarm rate ``--far``. The records share one simulation (the same speed): the operating
cells are not exercised here (tests/test_baselines.py does). As
:func:`epicycle.diagnosis.diagnose` does, the lines the noise-free healthy model carries leave the
families. ``--noise resonance`` is white noise plus a 15 dB resonance 3 Hz wide at 0.95·f_mesh (as
in bench_mismatch.py); ``band`` is band-limited to 0.5–1.6·f_mesh with a floor 30 dB down.
"""

from __future__ import annotations

import argparse
import math
import time
import warnings

import numpy as np

warnings.simplefilter("ignore")

from scipy.signal import butter, sosfiltfilt  # noqa: E402
from scipy.stats import binom, binomtest  # noqa: E402

from epicycle import load_preset, simulate  # noqa: E402
from epicycle.config import Spall  # noqa: E402
from epicycle.diagnosis import DiagnosisSettings, analyse  # noqa: E402
from epicycle.diagnosis.angle import angle_frame  # noqa: E402
from epicycle.diagnosis.baselines import null_from_baselines  # noqa: E402
from epicycle.diagnosis.lines import line_statistics  # noqa: E402
from epicycle.io import Recording  # noqa: E402

CHANNELS = ("motor_current", "generator_current")


def noise(rng, n: int, fs: float, kind: str, f_m: float) -> np.ndarray:
    white = rng.normal(size=n)
    if kind == "white":
        return white
    if kind == "band":
        x = sosfiltfilt(butter(4, [0.5 * f_m, 1.6 * f_m], "bandpass", fs=fs, output="sos"), white)
        x = x / np.std(x) + 0.03 * rng.normal(size=n)
    else:
        f = np.fft.rfftfreq(n, 1 / fs)
        gain = {
            "pink": 1 / np.sqrt(np.maximum(f, 0.1)),
            "red": 1 / np.maximum(f, 0.1),
            "resonance": np.sqrt(1 + 10**1.5 / (1 + ((f - 0.95 * f_m) / 1.5) ** 2)),
        }[kind]
        x = np.fft.irfft(np.fft.rfft(white) * gain, n)
    return x / np.std(x)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--healthy", type=int, default=300)
    ap.add_argument("--spalls", type=int, default=20)
    ap.add_argument("--spall-um", type=float, default=4.0)
    ap.add_argument("--baselines", type=int, default=3)
    ap.add_argument("--tone", type=float, default=0.25, help="tone amplitude × the noise σ")
    ap.add_argument("--far", type=float, default=0.1)
    ap.add_argument("--noise", choices=("white", "pink", "red", "band", "resonance"), default="white")
    ap.add_argument("--null-noise", choices=("white", "record"), default="white")
    args = ap.parse_args()
    paper = load_preset("paper", {"solver.initial_state": "operating_point"})
    healthy = simulate(paper, 20.0, 2000.0)
    spall = simulate(paper.with_defects(Spall(gear="sun", tooth=3, depth=args.spall_um * 1e-6)), 20.0, 2000.0)
    gs = paper.gear_set
    order = gs.ring_teeth - gs.n_planets * gs.ring_teeth / gs.sun_teeth
    f_m = gs.ring_teeth * float(np.mean(healthy["carrier_speed"])) / (2 * math.pi)
    rng = np.random.default_rng(10_000)

    def record(run, source="rec"):
        ch = {}
        for k in CHANNELS:
            sigma = np.std(run[k]) / 10
            tone = args.tone * sigma * rng.uniform(0.8, 1.2)
            line = tone * np.cos(order * run["carrier_angle"] + rng.uniform(0, 2 * np.pi))
            ch[k] = run[k] + line + sigma * noise(rng, run[k].size, run.fs, args.noise, f_m)
        return Recording(source, run.fs, ch, run["carrier_angle"], "angle channel")

    settings = DiagnosisSettings(false_alarm_rate=args.far, realizations=400, null_noise=args.null_noise)
    first = record(healthy)
    frame = angle_frame(paper, settings, first.carrier_angle, first.fs)
    t0 = time.perf_counter()
    # the healthy model's own lines leave the families, as diagnose() does (without this, a planet
    # line of the model at 6× its lobe noise sat in every record and decided the planet's count)
    clean = Recording("model", healthy.fs, {k: healthy[k] for k in CHANNELS}, healthy["carrier_angle"])
    model = analyse(frame.record(first), paper, settings, 1.0, frame.record(clean))
    baselines = [record(healthy, f"b{i}") for i in range(args.baselines)]
    tones, families, text = null_from_baselines(
        first, frame, paper, settings, model.families, CHANNELS, baselines, 1
    )
    base = analyse(frame.record(first), paper, settings, 1.0, families=families, tones=tones)
    print(f"null from the baselines: {text} ({time.perf_counter() - t0:.1f} s for both nulls)")
    guard = model.guard()
    at_tone = [float(line_statistics(*model.spectra[k], np.array([order]), guard)[0]) for k in CHANNELS]
    print(
        "the first record's line statistic at the tone's order, per channel: "
        + ", ".join(f"{x:.1f}" for x in at_tone)
    )
    nulls = {"model": model, "baselines": base}
    if (
        baselines
    ):  # diagnose(rec, config, baseline=b): the lines one measured record carries leave the families
        nulls["one baseline"] = analyse(frame.record(first), paper, settings, 1.0, frame.record(baselines[0]))
    counts = {k: 0 for k in nulls}
    found = {k: 0 for k in nulls}
    for i in range(args.healthy + args.spalls):
        defect = i >= args.healthy
        rec = frame.record(record(spall if defect else healthy))
        for name, a in nulls.items():
            r = analyse(
                rec, paper, settings, 1.0, thresholds=a.thresholds, families=a.families, indicators=False
            )
            flagged = any(r.statistics[loc] > r.thresholds[loc] for loc in r.statistics)
            if defect:
                found[name] += flagged
            else:
                counts[name] += flagged
    hi = int(binom.ppf(0.999, args.healthy, args.far))
    print(
        f"paper rig, 20 s at 2 kHz, {args.noise} noise at 20 dB, tone {args.tone:g} σ on order {order:g}; "
        f"designed rate {args.far:g} (99.9 % of binomial outcomes ≤ {hi} of {args.healthy})"
    )
    for name in nulls:
        rate = 100 * counts[name] / max(args.healthy, 1)
        lo, up = binomtest(counts[name], max(args.healthy, 1)).proportion_ci() if args.healthy else (0, 0)
        print(
            f"{name:12s} null: false alarms {counts[name]}/{args.healthy} = {rate:.1f} % "
            f"(95 % CI {100 * lo:.1f}–{100 * up:.1f} %); "
            f"{args.spall_um:g} µm sun spall detected {found[name]}/{args.spalls}"
        )


if __name__ == "__main__":
    main()
