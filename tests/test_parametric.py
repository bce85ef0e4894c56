"""The parametric resonance of ``nrel-5mw-pmsg`` near a carrier speed of 0.93 rad/s
(dynamics/parametric.py, docs/wind-turbine.md): the model's 12.41 Hz rotational mode (the
generator's inertia against the meshes, the rotor rigid on the carrier; ζ = 0.0016) is pumped by
the 3rd harmonic of the mesh stiffness, the one that reaches the rotational modes (3·19 ≡ 0 mod
3), where 3·f_m = 2·f_n. Its simulated oscillation grows only in a band of speeds centred where
the closed form puts it, decays elsewhere at the modal analysis's damping, needs the stiffness
to vary, and does not change with the solver's tolerance. The turbine (the rotor on its
compliant shaft) has no such zone between its controller's speeds."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy.signal import butter, sosfiltfilt

from epicycle import load_preset, simulate
from epicycle.diagnosis.applicability import speed_band
from epicycle.dynamics.modal import modes
from epicycle.dynamics.parametric import parametric_resonances, resonances_between

DURATION, FS = 5.0, 500.0


@pytest.fixture(scope="module")
def pmsg():
    return load_preset("nrel-5mw-pmsg")


@pytest.fixture(scope="module")
def zone(pmsg):
    (res,) = [r for r in parametric_resonances(modes(pmsg), harmonics=3) if r.frequency_hz < 100]
    return res


def growth(config, speed: float, f_n: float, **over) -> tuple[float, float]:
    """Growth rate (1/s) of the generator speed's oscillation near ``f_n`` in a run balanced at
    carrier speed ``speed`` from its operating point: log of the band RMS over [3.5, 4.5] s
    against [0.5, 1.5] s; and that last RMS (rad/s)."""
    sets = {"model.nominal_input_speed": speed, "solver.initial_state": "operating_point"} | over
    res = simulate(config.with_overrides(sets), DURATION, FS)
    w = res["generator_speed"]
    y = sosfiltfilt(butter(4, [0.7 * f_n, 1.35 * f_n], "bandpass", fs=FS, output="sos"), w - w.mean())
    t = res.time

    def rms(lo: float) -> float:
        return float(np.sqrt(np.mean(y[(t >= lo) & (t < lo + 1.0)] ** 2)))

    return math.log(rms(3.5) / rms(0.5)) / 3.0, rms(3.5)


def test_the_closed_form_centre_is_mode_frequency_over_the_order(zone):
    """ω_c = 2·f_n·2π/(l·Z_r): the 12.41 Hz mode, harmonic 3, carrier order 3 × 56 = 168."""
    assert zone.type == "rotational" and zone.harmonic == 3
    assert zone.frequency_hz == pytest.approx(12.41, abs=0.01) and zone.damping_ratio < 0.002
    assert zone.carrier_order == pytest.approx(168.0)
    assert zone.carrier_speed == pytest.approx(0.928, abs=1e-3)


def test_the_simulated_instability_sits_where_the_closed_form_puts_it(pmsg, zone):
    """Growing (> 0.5 /s) from 2 % below the closed-form speed to 1 % above it, decaying 4 % below
    and 3 % above: the zone (measured: about 0.905–0.945 rad/s, the fastest growth 1.2 /s at
    0.919) is centred within 1 % of ``4π·f_n/(3·Z_r)``."""
    shares = (0.96, 0.98, 0.99, 1.0, 1.01, 1.03)
    rates = {s: growth(pmsg, s * zone.carrier_speed, zone.frequency_hz)[0] for s in shares}
    grows = [s for s, r in rates.items() if r > 0.5]
    assert grows == [0.98, 0.99, 1.0, 1.01], rates
    assert rates[0.96] < 0 and rates[1.03] < 0, rates
    assert (grows[0] + grows[-1]) / 2 == pytest.approx(1.0, abs=0.01)


def test_away_from_it_the_mode_decays_at_its_modal_damping(pmsg, zone):
    """At 0.85 rad/s (8 % below) the oscillation decays at ζ·ω_n of the modal analysis (0.126 /s)."""
    rate, _ = growth(pmsg, 0.85, zone.frequency_hz)
    assert -rate == pytest.approx(zone.damping_ratio * 2 * math.pi * zone.frequency_hz, rel=0.1)


def test_it_is_parametric_and_converged(pmsg, zone):
    """Constant mesh stiffness: nothing grows (the transmission error is then steady); a solver
    100× tighter (DOP853, rtol 1e-9, atol 1e-11) gives the same growth to 1 %."""
    rate, _ = growth(pmsg, zone.carrier_speed, zone.frequency_hz)
    _, still = growth(pmsg, zone.carrier_speed, zone.frequency_hz, **{"mesh.stiffness_variation": 0.0})
    assert still < 1e-8
    tight = {"solver.method": "DOP853", "solver.rtol": 1e-9, "solver.atol": 1e-11}
    assert growth(pmsg, zone.carrier_speed, zone.frequency_hz, **tight)[0] == pytest.approx(rate, rel=0.01)


def test_the_turbine_has_no_zone_between_its_controllers_speeds():
    """nrel-5mw-turbine with the PMSG: its lowest modes are the low-speed shaft's 2.19 Hz and the
    meshes' 255 Hz (ζ 0.21, the carrier no longer carries the rotor), whose zones lie at 0.16
    and 19 rad/s, outside the 0.36–1.27 rad/s the controller runs at."""
    over = {"generator.enabled": True, "generator.kind": "pmsg", "drivetrain.ideal_generator": False}
    turbine = load_preset("nrel-5mw-turbine", over)
    band = speed_band(turbine)
    lo, hi = (2 * math.pi * band.low_hz / 0.9, 2 * math.pi * band.high_hz / 1.1)
    zones = parametric_resonances(modes(turbine))
    assert zones and not [z for z in zones if lo <= z.carrier_speed <= hi]


def test_the_zones_a_speed_range_crosses(pmsg):
    """What the stator profile names when it cannot follow a record: the 8 m/s turbulent records'
    0.86–1.04 rad/s cross the 12.41 Hz mode's zone; the 16 m/s ones' 1.2–1.32 rad/s cross none."""
    (zone,) = resonances_between(pmsg, 0.86, 1.04)
    assert zone.harmonic == 3 and zone.frequency_hz == pytest.approx(12.41, abs=0.01)
    assert resonances_between(pmsg, 1.2, 1.32) == []


def test_modes_lists_them_in_the_resonance_map(capsys):
    """``epicycle modes --campbell``: the zone at 8.87 rpm (0.9285 rad/s), harmonic 3 of the 12.41 Hz
    mode; harmonic 6 at half that speed."""
    from epicycle.cli.app import main

    assert main(["modes", "--preset", "nrel-5mw-pmsg", "--campbell", "--speed-range", "3:13", "--json"]) == 0
    zones = json.loads(capsys.readouterr().out)["campbell"]["parametric"]
    assert [z["harmonic"] for z in zones] == [6, 3]
    assert zones[1]["speed_rpm"] == pytest.approx(60 * zones[1]["carrier_speed"] / (2 * math.pi))
    assert zones[1]["speed_rpm"] == pytest.approx(8.8665, abs=1e-3)
