"""The record's own operating profile for a PMSG record: load and speed from the stator currents.

A turbine in turbulent wind never runs at one operating point: its speed swings by a few per cent
within a minute and its torque with it (region 2 follows ``k·ω²``). The null of the diagnosis
(the healthy model whose lines leave the families, :func:`epicycle.diagnosis.core.null_analysis`)
should run where the record ran. The stator currents say where, without any other channel:

* **load**: behind a converter that controls the currents in the rotor frame, the magnitude of
  the current space vector is the current's, and with ``i_d = 0`` (``generator.id_strategy =
  "zero"``) the torque is ``T_g = 1.5·p·ψ_m·|i|`` (:func:`stator_torque`; an MTPA machine's
  torque is read the same way, an approximation stated here). The diagnosis model is set to the
  record's mean torque (:func:`at_record_load`: the PMSG's ``torque_demand`` and the prescribed
  rotor torque ``G·r_out`` times it, which balances it through the loss-free gears);
* **speed**: the carrier angle from the electrical angle (:mod:`epicycle.diagnosis.stator`),
  followed to the tracking bandwidth of the angle domain, gives the carrier speed ``ω_c(t)``.
  The healthy model is a torque drive (the rotor torque prescribed, the PMSG braking at its
  demand), so the model is driven by the *torque* that makes its rigid drivetrain follow that
  speed: ``T(t) = T_0 + J·dω_c/dt`` (:func:`speed_following_torque`), with the drivetrain's
  inertia at the carrier ``J`` and the balancing torque ``T_0`` measured on the model itself (two
  short runs at ``T_0`` and ``T_0 + ΔT``: no inertia is retyped), then corrected once by the
  speed a first run missed (as the set-point profile of :mod:`epicycle.diagnosis.profile` is).

What is not rebuilt: the load's own swing within the record (the model brakes at the record's
mean torque, and its mesh load moves only with the inertial torque of the speed swing), and the
turbine around the gearbox (rotor inertia on a compliant shaft, the controller: the model knows
none of the turbine's data files).
"""

from __future__ import annotations

import numpy as np

from epicycle.diagnosis.stator import STATOR_PHASES, electrical_turns_per_carrier_turn, park_vector
from epicycle.io import ModelInputs, Recording

STEP_SHARE = 0.01  # the torque step that measures the inertia: 1 % of the balancing torque
PROBE_S = 1.0  # model time of each of the two probing runs
PROBE_FS = 500.0
PROFILE_TOLERANCE = 0.005  # the model follows the record's speed to 0.5 % RMS, else the mean-speed model


def stator_torque(recording, config) -> float:
    """The mean generator torque (N·m, braking) of a record of the three phase currents:
    ``1.5·p·ψ_m·|i|`` with ``|i|`` the mean magnitude of their space vector (``i_d = 0``).

    Examples
    --------
    >>> from epicycle.config import load_preset
    >>> cfg = load_preset("nrel-5mw-pmsg")
    >>> th = np.linspace(0.0, 60.0, 1000)
    >>> i = 1000.0 * np.stack([np.cos(th - k * 2 * np.pi / 3) for k in range(3)])
    >>> rec = Recording("r", 100.0, dict(zip(STATOR_PHASES, i)))
    >>> round(stator_torque(rec, cfg) / (1.5 * 3 * cfg.generator.flux_linkage * 1000.0), 9)
    1.0
    """
    gen = config.generator
    magnitude = np.abs(park_vector(*(recording.channels[k] for k in STATOR_PHASES)))
    return float(1.5 * gen.pole_pairs * gen.flux_linkage * magnitude.mean())


def at_record_load(config, torque: float, carrier_speed: float | None = None):
    """``config`` (a PMSG behind a prescribed rotor torque) at the generator torque ``torque``:
    the PMSG's demand, and the rotor torque that balances it through the loss-free gears. A
    turbine with a PMSG (a ``[rotor]``) instead goes to the steady wind whose operating point has
    that torque and the record's mean ``carrier_speed`` (rad/s), its controller held there
    (:func:`epicycle.diagnosis.stator_turbine.turbine_at_record`)."""
    from epicycle.diagnosis.stator_turbine import is_turbine_model, turbine_at_record

    if is_turbine_model(config) and carrier_speed is not None:
        return turbine_at_record(config, carrier_speed, torque)
    ratio = electrical_turns_per_carrier_turn(config) / config.generator.pole_pairs
    sets = {"generator.torque_demand": float(torque)}
    if config.motor.kind == "torque":
        sets["motor.torque"] = float(torque) * ratio
    return config.with_overrides(sets)


def follows_torque(config) -> bool:
    """Whether the healthy model of ``config`` is a PMSG behind a prescribed rotor torque (the
    drive :func:`stator_profile_recording` rebuilds; a turbine's rotor is not one)."""
    gen = config.generator
    return gen.enabled and gen.kind == "pmsg" and config.motor.kind == "torque" and config.rotor is None


def _carrier_speed(config, torque_series, w0: float, duration: float, fs: float):
    from epicycle.dynamics.simulation import simulate

    run = config.with_overrides({"model.nominal_input_speed": w0, "solver.initial_state": "operating_point"})
    inputs = None if torque_series is None else ModelInputs(torque_series=torque_series)
    return simulate(run, duration, fs, inputs=inputs)


def drivetrain_inertia(config, w0: float) -> tuple[float, float]:
    """The model's inertia at the carrier (kg·m²) and the rotor torque that holds its speed (N·m),
    measured at carrier speed ``w0`` (rad/s) from the mean acceleration of two short runs at the
    configured torque and 1 % above it."""
    t0 = config.motor.torque
    slopes = []
    for torque in (t0, t0 * (1 + STEP_SHARE)):
        res = _carrier_speed(config.with_overrides({"motor.torque": torque}), None, w0, PROBE_S, PROBE_FS)
        slopes.append(float(np.polyfit(res.time, res["carrier_speed"], 1)[0]))
    inertia = t0 * STEP_SHARE / (slopes[1] - slopes[0])
    return inertia, t0 - inertia * slopes[0]


def speed_following_torque(
    times: np.ndarray, speed: np.ndarray, inertia: float, balance: float
) -> np.ndarray:
    """The rotor torque ``balance + inertia·dω/dt`` that makes a rigid drivetrain follow the
    carrier speed ``speed`` (rad/s) at ``times`` (s).

    Examples
    --------
    >>> t = np.linspace(0.0, 10.0, 201)
    >>> T = speed_following_torque(t, 1.0 + 0.1 * np.sin(t), 2.0, 5.0)
    >>> bool(np.allclose(T[1:-1], 5.0 + 0.2 * np.cos(t[1:-1]), atol=1e-3))
    True
    """
    return balance + inertia * np.gradient(speed, times)


def _unstable_between(config, speed: np.ndarray) -> str:
    """Why the model cannot follow ``speed`` (rad/s) when it crosses a parametric resonance of a
    lightly damped mode (:func:`epicycle.dynamics.parametric.resonances_between`), or ''."""
    from epicycle.dynamics.parametric import resonances_between

    low, high = float(np.min(speed)), float(np.max(speed))
    zones = resonances_between(config, low, high)
    if not zones:
        return ""
    z = zones[0]
    return (
        f": the record's speed ({low:.3g}–{high:.3g} rad/s) crosses {z.carrier_speed:.3g} "
        f"rad/s, where the model's {z.frequency_hz:.4g} Hz {z.type} mode (ζ {z.damping_ratio:.2g}) is "
        f"parametrically unstable (mesh-stiffness harmonic {z.harmonic} at twice its frequency): its "
        "oscillation grows there, in the model, not necessarily in the machine"
    )


def stator_profile_recording(
    config, recording: Recording, angle: np.ndarray, tracking_hz: float, fs: float, channels
) -> tuple[Recording | None, str]:
    """The healthy model (``config`` at the record's load, no defects) driven by the rotor torque
    that makes it follow ``recording``'s carrier speed (from ``angle``, smoothed to
    ``tracking_hz``) over its whole length, sampled at ``fs`` (``channels`` through
    :func:`epicycle.diagnosis.stator.model_channels`, the model's carrier angle kept), and its
    description; (None, why) when the model does not follow that speed to ``PROFILE_TOLERANCE``
    and why, when the record crosses a parametric resonance of the model (the ``nrel-5mw-pmsg``
    stage, the rotor rigid on its carrier, is unstable from about 0.905 to 0.945 rad/s: its 12.41 Hz
    mode pumped by the 3rd mesh harmonic, docs/wind-turbine.md; a model driven through it carries
    an oscillation the turbine does not have, so the profile is not used there)."""
    from epicycle.diagnosis.profile import set_point_series
    from epicycle.diagnosis.stator import model_channels

    healthy = config.with_defects()
    t, w = set_point_series(healthy, angle, recording.fs, tracking_hz)  # carrier-drive speed, rad/s
    inertia, balance = drivetrain_inertia(healthy, float(w[0]))
    torque = speed_following_torque(t, w, inertia, balance)
    first = _carrier_speed(healthy, (t, torque), float(w[0]), recording.duration, fs)
    missed = w - np.interp(t, first.time, first["carrier_speed"])  # the drift of an open-loop drive
    torque = torque + inertia * np.gradient(missed, t) + inertia * missed / max(t[-1] - t[0], 1.0)
    res = _carrier_speed(healthy, (t, torque), float(w[0]), recording.duration, fs)
    miss = float(np.sqrt(np.mean((w - np.interp(t, res.time, res["carrier_speed"])) ** 2)) / np.mean(w))
    if not miss <= PROFILE_TOLERANCE:  # it did not follow (a parametric resonance the speed lingers in)
        return None, (
            f"the healthy model at the record's mean speed and load (driven along the record's speed "
            f"profile it missed it by {100 * miss:.2g} % RMS{_unstable_between(healthy, w)})"
        )
    run = Recording("model", res.fs, model_channels(res, channels), res["carrier_angle"])
    return run, (
        "the healthy model at the record's mean load driven by the rotor torque that follows the "
        f"record's speed profile (to {100 * miss:.2g} % RMS)"
    )


def severity_withheld(config, variation: float) -> str:
    """Why the size of a defect found in a PMSG's stator currents is not given (empty when it is):
    the severity fit runs ``config`` at the record's mean speed and load, and a model with no
    turbine around the gearbox (no ``[rotor]``) has its rotor rigid on the carrier. A record whose
    carrier speed varies by more than ±0.5 % (``variation``, half the range over the mean) was taken
    behind a varying drive — a turbine in wind, its rotor on a compliant low-speed shaft — whose
    transfer from the mesh to the generator is not the model's (measured on ``nrel-5mw-turbine``,
    docs/generator.md). The detection and the location stand; the size would be a wrong number."""
    from epicycle.diagnosis.profile import PROFILE_MIN_VARIATION

    if config.rotor is not None or not variation > PROFILE_MIN_VARIATION:
        return ""
    return (
        f"severity withheld: the record's speed varies by ±{100 * variation:.1f} % (a turbine in wind), "
        f"and the severity fit would run the model{' ' + config.name if config.name else ''} at the mean "
        "speed with its rotor "
        "rigid on the carrier, not on a compliant low-speed shaft: on nrel-5mw-turbine records its "
        "sun-family power per µm² was 3.5 to 3e6 times the turbine's line by line, and its sizes of "
        "20 µm spalls 0.05–106 µm (docs/generator.md)"
    )
