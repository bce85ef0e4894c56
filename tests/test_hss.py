"""The optional compliant high-speed shaft of the turbine drivetrain (issue 13, ``drivetrain.hss_stiffness``).

* modes: with a very stiff planetary stage the first two drivetrain modes are those of the free
  three-inertia chain rotor – low-speed shaft – stage – high-speed shaft – generator (the stage's
  rigid-body inertia from its parts and tooth counts, the generator and the high-speed shaft cast to
  the low-speed shaft through the total ratio N = 97), closed form to 1e-3; with the high-speed
  shaft stiff, the first mode tends to the rigid model's (≈ 2.2 Hz, the deck's two-inertia value);
* the energy ledger closes with the shaft's damping loss and its spring and generator energies, in
  turbulent wind, to 1e-6 of the aerodynamic input (ideal generator and PMSG);
* a stiff high-speed shaft gives the rigid model's rotor and generator speeds;
* behind the shaft the PMSG runs at the generator's own speed: the electrical angle (from the
  generator's angle, stage angle minus twist) advances at ``p·ω_g`` (the speed state).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from epicycle.config import load_preset
from epicycle.dynamics.modal import modes
from epicycle.dynamics.simulation import simulate
from epicycle.io import read_turbine_files

#: [assumption] docs/wind-turbine.md: a solid steel shaft, d = 0.2 m, L = 1 m: G·π·d⁴/(32·L)
HSS = {"drivetrain.hss_stiffness": 1.25e7, "drivetrain.hss_damping": 1.6e3}
#: the stage's meshes 1e13 N/m (the nrel-5mw preset's × ~10⁴)
STIFF_STAGE = {"mesh.sun_stiffness": 1e13, "mesh.ring_stiffness": 1e13}


@pytest.fixture(scope="module")
def data():
    return read_turbine_files(load_preset("nrel-5mw-turbine"))


def _three_inertia_modes(j1: float, j2: float, j3: float, k1: float, k2: float) -> np.ndarray:
    """The two elastic natural frequencies (Hz) of the free chain J1 –k1– J2 –k2– J3: the roots of
    ``λ² − λ·(k1·(1/J1 + 1/J2) + k2·(1/J2 + 1/J3)) + k1·k2·(J1 + J2 + J3)/(J1·J2·J3) = 0``."""
    b = k1 * (1 / j1 + 1 / j2) + k2 * (1 / j2 + 1 / j3)
    c = k1 * k2 * (j1 + j2 + j3) / (j1 * j2 * j3)
    disc = math.sqrt(b * b - 4 * c)
    return np.sqrt(np.array([(b - disc) / 2, (b + disc) / 2])) / (2 * math.pi)


def _stage_inertia(cfg, r_c: float) -> float:
    """The planetary stage's rigid-body inertia at the carrier (fixed ring): carrier, planets
    orbiting (N·m_p·r_c²) and spinning at 1 − Z_r/Z_p, the sun at 1 + Z_r/Z_s."""
    gs = cfg.gear_set
    spin = 1 - gs.ring_teeth / gs.planet_teeth
    sun = 1 + gs.ring_teeth / gs.sun_teeth
    planets = gs.n_planets * (gs.planet_mass * r_c**2 + gs.planet_inertia * spin**2)
    return gs.carrier_inertia + planets + gs.sun_inertia * sun**2


#: [assumption] the later stages' shafts and wheels, referred to the generator shaft (a tenth of
#: GenIner = 534.116 kg·m²): 5.0e5 kg·m² at the low-speed shaft, 30 × the planetary stage's own
GEARBOX = {"drivetrain.gearbox_inertia": 53.4}


@pytest.mark.parametrize("gearbox", [{}, GEARBOX])
def test_first_two_drivetrain_modes_are_the_three_inertia_chain(data, gearbox):
    """With ``drivetrain.gearbox_inertia`` the gearbox's later stages join the stage's side of the
    high-speed shaft, the chain's middle inertia: the closed form's modes are then 2.12 and 79.8 Hz
    (put on the generator's side instead, 2.12 and 423 Hz; left out, 2.21 and 423 Hz)."""
    from epicycle.dynamics.model import build_model
    from epicycle.io import ModelInputs

    cfg = load_preset("nrel-5mw-turbine", STIFF_STAGE | HSS | gearbox)
    res = modes(cfg)
    elastic = [m for m in res.modes if m.frequency_hz > 0]
    r_c = build_model(cfg, ModelInputs(turbine=data)).geometry.r_c
    ratio = cfg.generator.gear_ratio * (1 + cfg.gear_set.ring_teeth / cfg.gear_set.sun_teeth)
    assert ratio == pytest.approx(data.gearbox_ratio, rel=1e-12)
    stages = gearbox.get("drivetrain.gearbox_inertia", 0.0) * ratio**2
    closed = _three_inertia_modes(
        data.rotor_inertia,
        _stage_inertia(cfg, r_c) + stages,
        data.generator_inertia * ratio**2,
        data.shaft_stiffness,
        HSS["drivetrain.hss_stiffness"] * ratio**2,
    )
    found = np.array([elastic[0].frequency_hz, elastic[1].frequency_hz])
    np.testing.assert_allclose(found, closed, rtol=1e-3)
    # the stage (3.0e4 kg·m²) rings between the two shafts (1.2e11 N·m/rad cast to the low-speed shaft)
    if not gearbox:
        assert closed[0] == pytest.approx(2.2, abs=0.05) and 300 < closed[1] < 600
    # the first mode twists the low-speed shaft, the second the high-speed one
    assert elastic[0].strain_energy["low_speed_shaft"] > 0.9
    assert elastic[1].strain_energy["high_speed_shaft"] > 0.9
    assert res.coordinates[-1] == "generator"


def test_a_stiff_high_speed_shaft_gives_the_rigid_first_mode():
    """Up to 1e12 N·m/rad (9.4e15 at the low-speed shaft): the 2.2 Hz mode's eigenvalue is then
    7e-11 of the largest (7e-10 at 1e11), under the modal analysis's former rigid-body threshold,
    1e-9 of it (the mode was reported as a second rigid-body mode; the rigid body's own
    eigenvalue is 1e-16 of it: numerical zero)."""
    rigid = next(m for m in modes(load_preset("nrel-5mw-turbine")).modes if m.frequency_hz > 0)
    stiff = load_preset("nrel-5mw-turbine", {"drivetrain.hss_stiffness": 1e12})
    first = next(m for m in modes(stiff).modes if m.frequency_hz > 0)
    assert rigid.frequency_hz == pytest.approx(2.2, abs=0.05)
    assert first.frequency_hz == pytest.approx(rigid.frequency_hz, rel=1e-4)
    soft = load_preset("nrel-5mw-turbine", {"drivetrain.hss_stiffness": 1e6})
    assert next(m for m in modes(soft).modes if m.frequency_hz > 0).frequency_hz < first.frequency_hz


def _turbulent(extra: dict, duration: float = 5.0, fs: float = 200.0):
    over = {"wind.mean_speed": 8.0, "wind.turbulence_intensity": 0.17} | extra
    return simulate(load_preset("nrel-5mw-turbine", over), duration, fs)


@pytest.fixture(scope="module")
def turbulent():
    stiff = {"drivetrain.hss_stiffness": 1e9}
    # the shaft's run carries the later stages' inertia too: the ledger's kinetic energy holds it
    return {"rigid": _turbulent({}), "hss": _turbulent(HSS | GEARBOX), "stiff": _turbulent(stiff)}


def test_energy_ledger_closes_with_the_high_speed_shaft(turbulent):
    res = turbulent["hss"]
    e, ch = res.energy, res.channels
    assert e.input_work > 0 and e.generator_output > 0 and e.hss_damping_loss > 0
    assert abs(e.residual) <= 1e-6 * e.input_work
    spring = 0.5 * 1.25e7 * (ch["hss_twist"][-1] ** 2 - ch["hss_twist"][0] ** 2)
    assert e.hss_spring_energy_change == pytest.approx(spring, rel=1e-12)
    # the damping loss is the integral of c_h·slip²; the shaft's torque is k_h·φ_h + c_h·slip
    assert np.all(np.diff(ch["energy_hss_damping_loss"]) >= 0)
    slip = 24.573333333333334 * ch["sun_speed"] - ch["generator_speed"]
    torque = 1.25e7 * ch["hss_twist"] + 1.6e3 * slip
    np.testing.assert_allclose(ch["hss_torque"], torque, rtol=1e-12, atol=1e-6)
    # it carries the generator's torque (its mean, the generator's inertia aside)
    assert np.mean(ch["hss_torque"]) == pytest.approx(np.mean(ch["generator_torque_demand"]), rel=0.02)


def test_a_stiff_high_speed_shaft_gives_the_rigid_model(turbulent):
    rigid, stiff = turbulent["rigid"].channels, turbulent["stiff"].channels
    assert "hss_torque" not in rigid and "generator_angle" not in rigid
    # measured: 1.2e-7, 9.2e-7, 4.1e-7 and 4.9e-4 of each channel's peak (the low-speed shaft's
    # torque carries the stage's mesh-frequency ripple, which the shaft's 218 Hz mode moves)
    tolerances = {"rotor_speed": 1e-5, "generator_speed": 1e-5, "generator_torque_demand": 1e-5}
    tolerances["lss_torque"] = 2e-3
    for name, tol in tolerances.items():
        scale = np.max(np.abs(rigid[name]))
        assert np.max(np.abs(stiff[name] - rigid[name])) <= tol * scale, name
    assert np.ptp(rigid["rotor_speed"]) > 1e-3  # the wind moves the rotor


def test_pmsg_runs_at_the_generators_own_speed():
    over = {"generator.enabled": True, "generator.kind": "pmsg", "drivetrain.ideal_generator": False}
    res = _turbulent(over | HSS, duration=2.0, fs=2000.0)
    ch, e = res.channels, res.energy
    assert e.stator_copper_loss > 0 and e.converter_output > 0 and e.hss_damping_loss > 0
    assert abs(e.residual) <= 1e-6 * e.input_work
    rate = np.gradient(ch["electrical_angle"], res.time)
    p = res.config.generator.pole_pairs
    np.testing.assert_allclose(rate[1:-1], p * ch["generator_speed"][1:-1], rtol=1e-4)
    # the generator's own speed differs from the stage's cast through the ratio by the shaft's slip
    slip = res.config.generator.gear_ratio * ch["sun_speed"] - ch["generator_speed"]
    assert np.max(np.abs(slip)) > 1e-6


def test_a_streamed_run_with_the_shaft_is_the_run_in_memory(tmp_path):
    """The shaft's states and its ledger term in the streamed path (its own energy bookkeeping)."""
    import pandas as pd

    from epicycle.dynamics.result import SimulationResult
    from epicycle.dynamics.stream import simulate_to_file

    cfg = load_preset("nrel-5mw-turbine", HSS | {"wind.mean_speed": 14.0})
    res = simulate(cfg, 0.5, 200.0)
    simulate_to_file(cfg, 0.5, 200.0, tmp_path / "run.parquet")
    table = pd.read_parquet(tmp_path / "run.parquet")
    names = ("hss_torque", "generator_speed", "generator_angle", "energy_hss_damping_loss", "rotor_speed")
    for name in names:
        np.testing.assert_array_equal(table[name].to_numpy(), res.channels[name])
    saved = SimulationResult.load(tmp_path / "run.parquet").energy
    assert saved.hss_damping_loss == res.energy.hss_damping_loss > 0
    assert saved.residual == res.energy.residual
    assert saved.hss_spring_energy_change == pytest.approx(res.energy.hss_spring_energy_change, rel=1e-12)
