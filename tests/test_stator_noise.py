"""The SNR references of a stator record (diagnosis/stator_noise.py): the ripple of the current in
the rotor frame (the DC-current records' convention) and each phase's power; the Park transform's
scaling of per-phase noise, checked numerically."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from epicycle import load_preset
from epicycle.diagnosis import DiagnosisResult, DiagnosisSettings, diagnose
from epicycle.diagnosis.stator import (
    STATOR_PHASES,
    electrical_turns_per_carrier_turn,
    park_vector,
    phase_current_noise,
)
from epicycle.diagnosis.stator_noise import (
    DQ_PER_PHASE,
    dq_ripple_rms,
    mean_electrical_hz,
    ripple_cut_hz,
    snr_reference_ratio_db,
    stator_current_noise,
)
from epicycle.diagnosis.stator_profile import severity_withheld
from epicycle.diagnosis.swing import ripple_rms
from epicycle.errors import ConfigError, DataError
from epicycle.io import Recording
from epicycle.report.diagnosis import withheld

FS = 2000.0
N = 120_000  # 60 s


@pytest.fixture(scope="module")
def record():
    """Phase currents at 58.7 Hz whose rotor-frame i_q = 1500 A carries a 3 A ripple at 5 Hz and
    a slow 40 A swing at 0.02 Hz (below the tracking cut), i_d = 0; and their electrical angle
    (which turns 2 % faster and slower with the swing)."""
    t = np.arange(N) / FS
    theta = 2 * np.pi * 58.7 * t + 0.3 * np.sin(2 * np.pi * 0.02 * t)
    iq = 1500.0 + 40.0 * np.sin(2 * np.pi * 0.02 * t) + 3.0 * np.sin(2 * np.pi * 5.0 * t)
    phases = {k: iq * np.cos(theta + math.pi / 2 - n * 2 * np.pi / 3) for n, k in enumerate(STATOR_PHASES)}
    return phases, theta, iq


def dq(phases, theta):
    return park_vector(*(phases[k] for k in STATOR_PHASES)) * np.exp(-1j * theta)


def test_per_phase_noise_is_sqrt_two_thirds_on_each_rotor_frame_axis(record):
    """Independent white noise σ on each phase is σ·√(2/3) on i_d and on i_q (amplitude-invariant
    Park transform), uncorrelated between them, in a frame that turns with the rotor."""
    _, theta, _ = record
    rng = np.random.default_rng(3)
    sigma = 2.5
    noise = {k: rng.normal(scale=sigma, size=N) for k in STATOR_PHASES}
    n_dq = dq(noise, theta)
    assert DQ_PER_PHASE == pytest.approx(math.sqrt(2 / 3), rel=1e-15)
    for axis in (n_dq.real, n_dq.imag):
        assert np.std(axis) == pytest.approx(math.sqrt(2 / 3) * sigma, rel=0.01)
    assert abs(np.corrcoef(n_dq.real, n_dq.imag)[0, 1]) < 0.01
    # not the power-invariant √(2/3)·√(3/2) = 1, nor the phase's own σ
    assert np.std(n_dq.imag) < 0.85 * sigma


def test_ripple_reference_puts_the_dc_currents_noise_on_i_q(record):
    """At 20 dB (ripple) the noise on i_q is a tenth of i_q's ripple RMS above the tracking cut
    (the 5 Hz ripple's 3/√2 A, the slow swing left out), as a DC current of that ripple gets; the
    magnitude of the space vector gives the same reference as i_d, i_q from the angle."""
    phases, theta, iq = record
    cfg = load_preset("nrel-5mw-pmsg")
    cut = ripple_cut_hz(phases, FS, cfg)
    assert mean_electrical_hz(phases, FS) == pytest.approx(58.7, rel=1e-4)
    assert 0.1 < cut < 0.25  # the tracking bandwidth at the carrier speed of 58.7 Hz electrical
    ripple = 3.0 / math.sqrt(2)
    assert dq_ripple_rms(phases, FS, cut) == pytest.approx(ripple, rel=0.01)
    assert dq_ripple_rms(phases, FS, cut, theta) == pytest.approx(dq_ripple_rms(phases, FS, cut), rel=1e-6)
    assert ripple_rms(iq, FS, cut) == pytest.approx(ripple, rel=0.01)
    for angle in (None, theta):
        noisy = stator_current_noise(phases, FS, 20.0, np.random.default_rng(5), cfg, electrical_angle=angle)
        n_dq = dq(noisy, theta) - dq(phases, theta)
        assert np.std(n_dq.imag) == pytest.approx(0.1 * ripple, rel=0.02)
        assert np.std(n_dq.real) == pytest.approx(0.1 * ripple, rel=0.02)


def test_phase_reference_is_kept_and_the_ratio_converts_between_them(record):
    """``reference="phase"`` is the phase-power convention (the same draw as phase_current_noise);
    the ratio in dB is the difference of the noise powers the two references put on a phase."""
    phases, _, _ = record
    cfg = load_preset("nrel-5mw-pmsg")
    by_phase = stator_current_noise(phases, FS, 60.0, np.random.default_rng(8), cfg, reference="phase")
    same = phase_current_noise(phases, 60.0, np.random.default_rng(8))
    assert all(np.array_equal(by_phase[k], same[k]) for k in STATOR_PHASES)
    by_ripple = stator_current_noise(phases, FS, 20.0, np.random.default_rng(9), cfg)
    ratio = snr_reference_ratio_db(phases, FS, ripple_cut_hz(phases, FS, cfg))
    # Î = 1500 A: P = Î²/2; R = 3/√2 A: ratio = 10·log10(⅔·P/R²) = 10·log10(⅔·1500²/9) = 52.2 dB
    assert ratio == pytest.approx(10 * math.log10(2 / 3 * 1500.0**2 / 9.0), abs=0.1)
    power = {
        name: np.mean([np.mean((x[k] - phases[k]) ** 2) for k in STATOR_PHASES])
        for name, x in (("phase", by_phase), ("ripple", by_ripple))
    }
    # a ripple SNR of 20 dB is the noise of a phase SNR of 20 + ratio dB
    assert 10 * math.log10(power["ripple"] / power["phase"]) == pytest.approx(60.0 - (20.0 + ratio), abs=0.1)


def test_unknown_reference_is_refused(record):
    phases, _, _ = record
    with pytest.raises(ConfigError, match="ripple, phase") as err:
        stator_current_noise(
            phases, FS, 20.0, np.random.default_rng(0), load_preset("nrel-5mw-pmsg"), reference="dc"
        )
    assert err.value.parameter == "reference"
    t = np.arange(N) / FS
    steady = {
        k: 1500.0 * np.cos(2 * np.pi * 58.7 * t - n * 2 * np.pi / 3) for n, k in enumerate(STATOR_PHASES)
    }
    with pytest.raises(DataError, match="no ripple") as err:
        stator_current_noise(steady, FS, 20.0, np.random.default_rng(0), load_preset("nrel-5mw-pmsg"))
    assert err.value.parameter == "reference"


def test_severity_withheld_only_for_a_varying_speed_without_the_turbine():
    pmsg = load_preset("nrel-5mw-pmsg")
    why = severity_withheld(pmsg, 0.04)
    assert why.startswith("severity withheld") and "±4.0 %" in why and "nrel-5mw-pmsg" in why
    assert severity_withheld(pmsg, 0.004) == ""  # constant speed: the model's own case, sized
    turbine = load_preset("nrel-5mw-turbine")
    assert severity_withheld(turbine, 0.04) == ""  # a model with the turbine around the gearbox


def test_stator_record_at_varying_speed_is_not_given_a_wrong_size():
    """Phase currents whose carrier speed swings ±3 % (0.1 Hz) with a 5 mrad phase modulation at
    the sun's defect order on the electrical angle and a 0.2 % ripple on i_q, noise 20 dB below
    that ripple (a draw the diagnosis is not told), diagnosed with the stage-and-PMSG model: the
    defect is found on the sun, and its size is withheld with the reason — in the result, its
    report and its JSON — not given as a number. (On 60 s turbulent turbine records the fit gave
    0.05–2.5 µm for 20 µm sun spalls: benchmarks/bench_stator.py, docs/generator.md.)"""
    pmsg = load_preset("nrel-5mw-pmsg")
    fs, duration, f_c = 500.0, 12.0, 0.2016
    t = np.arange(int(duration * fs)) / fs
    theta_c = 2 * np.pi * f_c * (t + 0.03 / (2 * np.pi * 0.1) * np.sin(2 * np.pi * 0.1 * t))
    theta_e = electrical_turns_per_carrier_turn(pmsg) * theta_c
    theta_e += 5e-3 * sum(np.sin(3 * k * 56 / 19 * theta_c) for k in range(2, 11))  # the sun family
    theta_e += 2e-3 * np.sin(3 * 56 * theta_c)  # the mesh line the model expects (3 f_mesh)
    iq = 1500.0 * (1 + 0.002 * np.sin(2 * np.pi * 3.0 * t))
    phases = {k: iq * np.cos(theta_e - n * 2 * np.pi / 3) for n, k in enumerate(STATOR_PHASES)}
    noisy = stator_current_noise(phases, fs, 20.0, np.random.default_rng(41), pmsg)
    res = diagnose(Recording("swing", fs, noisy), pmsg, settings=DiagnosisSettings(realizations=40))
    assert res.detected and res.location == "sun" and "(±2.8 %)" in res.speed_text
    if res.severity is not None:  # a size, then its interval covers what the model would need
        pytest.fail(f"a size was given: {res.severity}")
    assert res.severity_note.startswith("severity withheld") and "rigid on the carrier" in res.severity_note
    assert res.severity_interval is None and res.te_area is None and res.crack_equivalent is None
    assert "Severity: severity withheld" in res.to_markdown()
    assert any(item.startswith("Severity: severity withheld") for item in withheld(res))  # the HTML report
    assert DiagnosisResult.from_dict(json.loads(res.to_json())).severity_note == res.severity_note
