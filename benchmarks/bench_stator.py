"""Diagnosis from the stator currents of the NREL 5 MW turbine in turbulent wind (issue 13).

Records: ``nrel-5mw-turbine`` with the PMSG (ROSCO, pitch, the compliant low-speed shaft),
turbulent wind (IEC Kaimal, turbulence intensity ``--ti``) at 8 and 16 m/s mean, ``--duration``
s at ``--fs`` Hz; healthy (wind seeds 0…``--healthy``−1), with a 20 µm spall on sun tooth 5 and
with one on tooth 7 of planet 2 (wind seeds 0…``--defect-seeds``−1). Only the three phase
currents go to the diagnosis, with white noise on each at SNR dB below the ``--snr-reference``
(``epicycle.diagnosis.stator_noise``): ``ripple`` (default; the DC-current records' convention)
the ripple RMS of the current in the rotor frame above the tracking cut, the noise on each dq axis
SNR dB below it; ``phase`` that phase current's own power (its mean square, the fundamental
included), over the whole band 0…fs/2. One noise draw per record and SNR; each record's line
prints the reference used and ``phase/ripple``, the dB by which the phase reference lies above the
ripple reference for that record (a ripple SNR s is the noise of a phase SNR s + that). The
carrier angle is the currents' electrical angle (no tacho), the model ``nrel-5mw-pmsg`` (the
stage and the PMSG, rotor rigid on the carrier: none of the turbine). The planet's statistic on
these records is the weighted comb of ``epicycle.diagnosis.stator_statistic``.

Printed per wind speed and SNR: the defects found (detected) and located (the right gear), the
false alarms among the healthy records, the records answered "not applicable" (refused: a
healthy one so answered is no alarm, but not diagnosed either), and the null each used. The
simulations are kept in ``--cache`` (one ``.npz`` per record; default in the temporary folder)
so that the SNR sweep reruns only the diagnosis.

    python benchmarks/bench_stator.py                  # 20 dB (ripple), 3 wind seeds per defect, 4 healthy
    python benchmarks/bench_stator.py --snr-reference phase --snr 20 60 70 80 90
    python benchmarks/bench_stator.py --model turbine --cache /work/runs/stator_cache   # sized

With ``--model turbine`` the diagnosis model is the turbine itself (``nrel-5mw-turbine-pmsg``): the
records' sizes are fitted (``epicycle.diagnosis.stator_turbine``: the operating point inferred from
the record, the fit on the family lines the record can measure) and printed with their 95 %
intervals against the true 20 µm, with each diagnosis's wall and CPU time.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))
warnings.simplefilter("ignore")

from epicycle import load_preset, simulate  # noqa: E402
from epicycle.config import Spall  # noqa: E402
from epicycle.diagnosis import DiagnosisSettings, diagnose  # noqa: E402
from epicycle.diagnosis.stator import STATOR_PHASES  # noqa: E402
from epicycle.diagnosis.stator_noise import (  # noqa: E402
    SNR_REFERENCES,
    ripple_cut_hz,
    snr_reference_ratio_db,
    stator_current_noise,
)
from epicycle.io import Recording  # noqa: E402

DEFECTS = {
    "healthy": None,
    "sun": Spall(gear="sun", tooth=5, depth=20e-6),
    "planet": Spall(gear="planet", planet=2, tooth=7, depth=20e-6),
}


def record(wind: float, kind: str, seed: int, args) -> dict[str, np.ndarray]:
    """The three phase currents of one turbine run (cached), and the true mean carrier speed."""
    path = (
        Path(args.cache) / f"{wind:g}ms_{kind}_seed{seed}_{args.duration:g}s_{args.fs:g}Hz_ti{args.ti:g}.npz"
    )
    if path.exists():
        return dict(np.load(path))
    over = {
        "generator.enabled": True,
        "generator.kind": "pmsg",
        "drivetrain.ideal_generator": False,
        "wind.mean_speed": wind,
        "wind.turbulence_intensity": args.ti,
        "wind.seed": seed,
    }
    cfg = load_preset("nrel-5mw-turbine", over)
    defect = DEFECTS[kind]
    t0 = time.perf_counter()
    res = simulate(cfg.with_defects(*([defect] if defect else [])), args.duration, args.fs)
    print(f"  simulated {path.name} in {time.perf_counter() - t0:.0f} s", flush=True)
    out = {k: np.asarray(res[k]) for k in STATOR_PHASES}
    out["carrier_speed"] = np.asarray(res["carrier_speed"])
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez(path, **out)
    return out


def diagnosis_model(wind: float, nominal: str, kind: str = "pmsg", model_wind: float | None = None):
    """``nrel-5mw-pmsg``, with ``--nominal wind`` its nominal speed the turbine's steady rotor speed
    at ``wind`` (``epicycle.dynamics.turbine.turbine_operating_point``): the speed a user states
    for the operating condition the record was taken in. With ``--model turbine`` the turbine
    itself, ``nrel-5mw-turbine-pmsg`` (the records' machine; its ``wind.mean_speed`` the preset's
    8 m/s unless ``--model-wind``: the diagnosis infers the operating point from the record)."""
    if kind == "turbine":
        over = {} if model_wind is None else {"wind.mean_speed": model_wind}
        return load_preset("nrel-5mw-turbine-pmsg", over)
    model = load_preset("nrel-5mw-pmsg")
    if nominal == "rated":
        return model
    from epicycle.dynamics.turbine import turbine_operating_point
    from epicycle.io import read_model_inputs

    turbine = load_preset("nrel-5mw-turbine", {"wind.mean_speed": wind})
    op = turbine_operating_point(turbine, read_model_inputs(turbine).turbine, wind)
    print(f"  {wind:g} m/s: nominal carrier speed {op.rotor_speed:.4f} rad/s (steady operating point)")
    return model.with_overrides({"model.nominal_input_speed": op.rotor_speed})


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--wind", type=float, nargs="+", default=[8.0, 16.0])
    ap.add_argument("--snr", type=float, nargs="+", default=[20.0])
    ap.add_argument(
        "--snr-reference",
        choices=SNR_REFERENCES,
        default="ripple",
        help="what the SNR is below: the rotor-frame current's ripple (as the DC currents') "
        "or each phase's power",
    )
    ap.add_argument("--healthy", type=int, default=4, help="healthy records (wind seeds) per wind speed")
    ap.add_argument("--defect-seeds", type=int, default=3, help="wind seeds per defect")
    ap.add_argument("--kinds", nargs="+", choices=("sun", "planet"), default=["sun", "planet"])
    ap.add_argument("--duration", type=float, default=60.0)
    ap.add_argument("--fs", type=float, default=2000.0)
    ap.add_argument("--ti", type=float, default=0.1, help="turbulence intensity")
    ap.add_argument("--cache", default=str(Path(tempfile.gettempdir()) / "epicycle_bench_stator"))
    ap.add_argument("--seed", type=int, default=7, help="noise seed")
    ap.add_argument(
        "--nominal",
        choices=("rated", "wind"),
        default="rated",
        help="the diagnosis model's nominal speed: the preset's (rated) or the turbine's steady "
        "rotor speed at the mean wind (the refusal's speed band is the controller's, either way)",
    )
    ap.add_argument(
        "--model",
        choices=("pmsg", "turbine"),
        default="pmsg",
        help="the diagnosis model: nrel-5mw-pmsg (the stage and the PMSG, rotor rigid on the "
        "carrier: sizes withheld) or nrel-5mw-turbine-pmsg (the turbine itself: sized)",
    )
    ap.add_argument(
        "--model-wind", type=float, default=None, help="--model turbine: the model's wind.mean_speed"
    )
    args = ap.parse_args()
    # the turbine's severity runs at the default length (40 periods of the lowest defect frequency):
    # 12 s resolves only the family's first lines under the mesh line's leakage (docs/generator.md)
    duration = None if args.model == "turbine" else 12.0
    settings = DiagnosisSettings(realizations=100, severity_duration=duration)
    rows, sizes = [], []
    for wind in args.wind:
        model = diagnosis_model(wind, args.nominal, args.model, args.model_wind)
        seeds = range(args.defect_seeds)
        runs = [(k, s) for k in args.kinds for s in seeds]
        runs += [("healthy", s) for s in range(args.healthy)]
        recs = {(kind, seed): record(wind, kind, seed, args) for kind, seed in runs}
        for snr in args.snr:
            found = located = alarms = refused = 0
            for (kind, seed), rec in recs.items():
                rng = np.random.default_rng(args.seed + seed)
                phases = {k: rec[k] for k in STATOR_PHASES}
                ratio = snr_reference_ratio_db(phases, args.fs, ripple_cut_hz(phases, args.fs, model))
                noisy = Recording(
                    f"{kind}{seed}",
                    args.fs,
                    stator_current_noise(phases, args.fs, snr, rng, model, reference=args.snr_reference),
                )
                t0, c0 = time.perf_counter(), time.process_time()
                r = diagnose(noisy, model, settings=settings)
                wall, cpu = time.perf_counter() - t0, time.process_time() - c0
                refused += r.status != "diagnosed"
                if kind == "healthy":
                    alarms += bool(r.detected)
                else:
                    found += bool(r.detected)
                    located += r.location == kind
                why = r.not_applicable_reason if r.status != "diagnosed" else ""
                ratios = {k: round(v / r.thresholds[k], 2) for k, v in r.statistics.items()}
                note = r.severity_note
                size = "None" if r.severity is None else f"{r.severity * 1e6:.2f} µm"
                if r.severity_interval is not None:
                    size += " [{:.2f}, {:.2f}] µm".format(*(x * 1e6 for x in r.severity_interval))
                if kind != "healthy" and r.severity is not None:
                    sizes.append((wind, snr, kind, seed, r.severity, r.severity_interval))
                print(
                    f"  {wind:g} m/s {snr:g} dB ({args.snr_reference}; phase/ripple {ratio:.1f} dB) "
                    f"{kind:7s} seed {seed}: {r.status} detected={r.detected} location={r.location} "
                    f"severity={size} {note} "
                    f"ratios={ratios} ({wall:.1f} s wall, {cpu:.1f} s CPU) {why}\n"
                    f"      null: {r.null_source}",
                    flush=True,
                )
            rows.append((wind, snr, found, located, alarms, args.healthy, refused, len(recs)))
    n_def = len(args.kinds) * args.defect_seeds
    print(f"\nSNR relative to the {args.snr_reference} reference")
    print(f"wind m/s  SNR dB  found/{n_def}  located/{n_def}  false alarms  not applicable (of all records)")
    for wind, snr, found, located, alarms, n, refused, total in rows:
        print(f"{wind:8g}  {snr:6g}  {found:7d}  {located:9d}  {alarms:7d}/{n}  {refused:9d}/{total}")
    if sizes:
        print(f"\nsizes of the {DEFECTS['sun'].depth * 1e6:g} µm spalls (µm; 95 % interval)")
        for wind, snr, kind, seed, size, (low, high) in sizes:
            true = DEFECTS[kind].depth
            inside = "contains" if low <= true <= high else "MISSES"
            print(
                f"{wind:8g} m/s {snr:4g} dB {kind:7s} seed {seed}: {size * 1e6:6.2f} "
                f"({100 * (size / true - 1):+.0f} %) [{low * 1e6:.2f}, {high * 1e6:.2f}] {inside} the truth"
            )


if __name__ == "__main__":
    main()
