"""The NREL 5 MW turbine around the gearbox over 60 s of turbulent wind: speed, and the 60 s figures
of issue 13 that the test suite checks on shorter runs.

Speed: 60 s of ``nrel-5mw-turbine`` in IEC 61400-1 class B turbulence at 8 m/s, output at 10 kHz
(in memory, ROSCO every 10 ms), against a plain baseline measured in the same run: the
``nrel-5mw`` preset (the same stage between a constant rotor torque and a DC generator, rotor
rigid on the carrier, no controller) over the same 60 s at 10 kHz. Medians of ``--repeats``;
the turbulence is generated once before (its time is printed apart).

Figures (at 8 and 16 m/s, 60 s, output at 100 Hz): the rotor-effective turbulence intensity of
the record against the configured one times the disk-averaging factor; the rotor speed's
correlation with ``rosco.toolbox.sim`` on the same wind; rotor speed, pitch, generator torque and
power means against it; the energy ledger's residual over the aerodynamic input.

    python benchmarks/bench_turbine.py              # speed (3 repeats) and figures
    python benchmarks/bench_turbine.py --quick      # 5 s runs, one repeat
    python benchmarks/bench_turbine.py --skip-figures --hss 1.25e7   # and with a compliant
                                                    # high-speed shaft (N·m/rad), same run
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import time
import warnings
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))
warnings.simplefilter("ignore")

from turbine_reference import rosco_sim  # noqa: E402

from epicycle import load_preset, simulate  # noqa: E402
from epicycle.dynamics.turbine import with_wind  # noqa: E402
from epicycle.io import read_model_inputs  # noqa: E402
from epicycle.rotor.wind import disk_average_factor  # noqa: E402


def iec_b(v: float) -> float:
    return 0.14 * (0.75 * v + 5.6) / v


def turbine_config(v: float):
    return load_preset("nrel-5mw-turbine", {"wind.mean_speed": v, "wind.turbulence_intensity": iec_b(v)})


def speed(duration: float, repeats: int, hss: float | None = None) -> None:
    cfg = turbine_config(8.0)
    t0 = time.perf_counter()
    inputs = with_wind(cfg, read_model_inputs(cfg), duration)
    t_inputs = time.perf_counter() - t0
    simulate(cfg, 1.0, 10_000.0, inputs=inputs)  # compiled (segments of both layouts), ROSCO loaded
    plain = load_preset("nrel-5mw")
    simulate(plain, 1.0, 10_000.0)
    walls, plains, steps, cpus = [], [], [], [[], []]
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        res = simulate(cfg, duration, 10_000.0, inputs=inputs)
        walls.append(time.perf_counter() - t0)
        cpus[0].append(time.process_time() - c0)
        steps.append(res.solver["steps"])
        t0, c0 = time.perf_counter(), time.process_time()
        base = simulate(plain, duration, 10_000.0)
        plains.append(time.perf_counter() - t0)
        cpus[1].append(time.process_time() - c0)
    w, p = statistics.median(walls), statistics.median(plains)
    cw, cp = (statistics.median(c) for c in cpus)
    print(f"speed: {duration:g} s at 10 kHz, medians of {repeats}")
    print(f"  files and turbulence (once): {t_inputs:.2f} s")
    print(
        f"  nrel-5mw-turbine turbulent 8 m/s: {w:.2f} s ({duration / w:.1f}× real time), "
        f"CPU {cw:.2f} s (both threads), {steps[0]} steps"
    )
    print(
        f"  nrel-5mw (plain baseline):         {p:.2f} s ({duration / p:.1f}× real time), "
        f"CPU {cp:.2f} s, {base.solver['steps']} steps"
    )
    verdict = "met" if w <= 3.0 else "NOT met"
    print(f"  ratio turbine / plain: {w / p:.2f} (CPU {cw / cp:.2f}); target ≤ 3 s: {verdict}")
    if hss is not None:
        compliant(cfg, inputs, duration, repeats, hss, cw)


def compliant(cfg, inputs, duration: float, repeats: int, hss: float, rigid_cpu: float) -> None:
    """The same turbulent run with a compliant high-speed shaft (``drivetrain.hss_stiffness``)."""
    cfg = cfg.with_overrides({"drivetrain.hss_stiffness": hss})
    simulate(cfg, 1.0, 10_000.0, inputs=inputs)
    cpus, steps = [], 0
    for _ in range(repeats):
        c0 = time.process_time()
        steps = simulate(cfg, duration, 10_000.0, inputs=inputs).solver["steps"]
        cpus.append(time.process_time() - c0)
    c = statistics.median(cpus)
    print(
        f"  with hss_stiffness = {hss:g} N·m/rad: CPU {c:.2f} s, {steps} steps; "
        f"CPU / rigid turbine {c / rigid_cpu:.2f}"
    )


def figures(duration: float) -> None:
    print(f"figures: {duration:g} s, output 100 Hz, ROSCO every 10 ms")
    for v in (8.0, 16.0):
        cfg = turbine_config(v)
        res = simulate(cfg, duration, 100.0)
        ch = res.channels
        ref = rosco_sim(cfg, res.time, ch["wind_speed"])
        factor = disk_average_factor(v, duration, cfg.wind.time_step, 63.0, 90.0, cfg.wind.grid_points)
        ti = np.std(ch["wind_speed"]) / np.mean(ch["wind_speed"])
        expected = iec_b(v) * math.sqrt(factor)
        after = res.time >= 1.0
        r = np.corrcoef(ch["rotor_speed"][after], ref.rotor_speed[after])[0, 1]
        print(
            f"  {v:g} m/s, TI {iec_b(v):.3f}: rotor-effective TI {ti:.4f}, expected "
            f"{expected:.4f} (disk factor {factor:.3f}): {ti / expected - 1:+.1%}"
        )
        print(f"    rotor speed correlation with rosco.toolbox.sim: {r:.4f}")
        for name, ours in (
            ("rotor_speed", "rotor_speed"),
            ("pitch", "pitch_angle"),
            ("generator_torque", "generator_torque_demand"),
            ("generator_power", "generator_power"),
        ):
            a, b = np.mean(ch[ours]), np.mean(getattr(ref, name))
            print(f"    mean {name}: {a:.6g} vs {b:.6g} ({(a - b) / max(abs(b), 1e-12):+.3%})")
        e = res.energy
        print(
            f"    energy residual {e.residual:.3g} J = {e.residual / e.input_work:.2e} of the "
            "aerodynamic input"
        )


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--skip-figures", action="store_true")
    ap.add_argument("--hss", type=float, default=None, help="also time a compliant high-speed shaft, N·m/rad")
    a = ap.parse_args()
    duration = 5.0 if a.quick else 60.0
    speed(duration, 1 if a.quick else a.repeats, a.hss)
    if not a.skip_figures:
        figures(duration)


if __name__ == "__main__":
    main()
