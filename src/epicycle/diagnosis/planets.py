"""Which planet: from the currents' mesh phase (with a carrier angle,
:mod:`~epicycle.diagnosis.planet_phase`) or from a ring-mounted transducer's windowed averages
(McFadden), and why a planet is not named otherwise."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from epicycle.diagnosis.planet_phase import identify_planet_by_phase, planet_delays

SAMPLES_PER_TOOTH = 16  # angle resolution of the synchronous averages over a planet's turn
PLANET_RATIO = 1.3  # windowed-average RMS of the named planet over the next one
MIN_PLANET_TURNS = 8  # planet turns relative to the carrier for the windowed averages


def impact_phases(config) -> np.ndarray:
    """Mesh phase (periods, in [0, 1)) at which each planet's teeth meet the sun (column 0) and
    the ring (column 1), relative to planet 1's (:func:`epicycle.gears.geometry.planet_tooth_count`):
    the only thing in the currents that tells the planets apart."""
    phases = np.mod(-planet_delays(config), 1.0)
    phases[np.isclose(phases, 1.0, atol=1e-9) | np.isclose(phases, 0.0, atol=1e-9)] = 0.0
    return phases


FIXED_ZERO = ("angle channel", "tacho")  # angle sources whose zero is the carrier's own


def angle_zero_misfit(recording, planet1_angle_deg: float | None = None) -> str | None:
    """Why the carrier angle of ``recording`` cannot name a planet, or None when it can.

    A planet is named from where the defect's impacts fall against the carrier angle (or, with a
    ring transducer, from when each planet passes it), so the angle's zero must be the carrier's:
    an angle channel or a once-per-revolution tacho (``recording.angle_source``), planet 1 at the
    angle ``planet1_angle_deg`` (0 when not stated). An angle integrated from a speed channel,
    one from a tacho of several pulses per revolution, or the tacholess estimate (no angle in the
    record) has an arbitrary zero: a planet named from it may be another. Stating
    ``planet1_angle_deg`` fixes the zero of a recorded angle; nothing fixes the tacholess one.

    Examples
    --------
    >>> import numpy as np
    >>> from epicycle.io import Recording
    >>> rec = Recording("r", 100.0, {"motor_current": np.ones(4)}, np.arange(4.0), "speed channel")
    >>> angle_zero_misfit(rec)
    'the carrier angle has no fixed zero (speed channel)'
    >>> angle_zero_misfit(rec, planet1_angle_deg=30.0) is None
    True
    """
    if recording.carrier_angle is None:
        return "the carrier angle has no fixed zero (tacholess)"
    if recording.angle_source in FIXED_ZERO or planet1_angle_deg is not None:
        return None
    return f"the carrier angle has no fixed zero ({recording.angle_source})"


def _no_zero_text(zero: str, offsets: str) -> str:
    return (
        f"planet not named: {zero}; the planets differ only in where their impacts fall against the "
        f"carrier angle ({offsets}), which needs a carrier angle whose zero is the carrier's: an angle "
        "channel or a once-per-revolution tacho, or the recorded angle at which planet 1 stands at the "
        "reference stated (planet1_angle_deg, --planet1-angle); a planet named from an arbitrary "
        "zero may be another, so it does not name one"
    )


def planet_reason(config, recording, planet1_angle_deg: float | None = None) -> str:
    """Why the planet is or is not named (see docs/diagnosis.md).

    The currents see every planet through the same shafts; a tooth of planet n meets its meshes
    at the same phase of *its own* mesh cycles as planet 1's teeth do of theirs, so against planet
    1 its impacts are delayed by its mesh phase (:func:`impact_phases`). Planets whose meshes are
    in phase (equal spacing with N dividing Z_s and Z_r) cannot be told apart by the currents.
    Either way the carrier angle must have a fixed zero (:func:`angle_zero_misfit`).
    """
    gs = config.gear_set
    if gs.n_planets == 1:
        return "the set has one planet"
    zero = angle_zero_misfit(recording, planet1_angle_deg)
    if "vibration" in recording.channels and recording.carrier_angle is not None:
        if zero:
            return _no_zero_text(zero, "each planet passes the ring transducer at its own carrier angle")
        return (
            "not identified: a ring-mounted transducer hears each planet loudest as it passes; the "
            "signature did not single one out, so it does not name a planet"
        )
    phases = impact_phases(config)
    sun, ring = (", ".join(f"{x:.3g}" for x in phases[:, i]) for i in (0, 1))
    if all(len(set(np.round(phases[:, i], 9))) == 1 for i in (0, 1)):
        return (
            f"not identifiable: the planets' meshes are in phase (Z_s = {gs.sun_teeth}, "
            f"Z_r = {gs.ring_teeth}, N = {gs.n_planets} at these positions), so a defect on any planet "
            "strikes at the same mesh phase and the currents cannot tell the planets apart"
        )
    offsets = f"mesh phases relative to planet 1: {sun} on the sun flank, {ring} on the ring flank"
    if zero:
        return _no_zero_text(zero, offsets)
    return (
        f"not identified: the planets' impacts differ only in their mesh phase ({offsets}); "
        "the signature did not single one out, so it does not name a planet"
    )


def planet_turns(recording, config) -> float:
    """Turns of the planets relative to the carrier that the record's carrier angle covers."""
    gs = config.gear_set
    span = recording.carrier_angle[-1] - recording.carrier_angle[0]
    return span * gs.ring_teeth / gs.planet_teeth / (2 * math.pi)


def planet_averages(recording, config) -> dict[int, np.ndarray]:
    """McFadden's windowed averages of the ``vibration`` channel, one per planet.

    Each sample is weighted by a Hann window of span 2π/N around the moment planet n passes the
    transducer (``vibration.sensor_angle_deg``; the carrier angle is zero when planet 1 is at the
    reference) and averaged synchronously with the planets' rotation relative to the carrier
    (``Z_r·θ_c/Z_p``: Z_p mesh periods per turn). The average is the weighted *median* over the
    turns, not McFadden's mean: a transient confined to a few turns (a start-up, a gust) would
    otherwise load the average of whichever planet passed the transducer then (a simulated
    record's first 0.5 s made planet 1's residual 5× the others'). Returns each planet's average
    over one turn (``SAMPLES_PER_TOOTH`` per tooth) with the mesh harmonics (orders that are
    multiples of Z_p) and DC removed: what is left is what that planet's own teeth add.

    McFadden 1994, "Window functions for the calculation of the time domain averages of the
    vibration of the individual planet gears and sun gear in an epicyclic gearbox", J. Vib. Acoust.
    116:179-187.
    """
    from epicycle.dynamics.sensors import transmission_window
    from epicycle.gears.geometry import planet_positions

    gs = config.gear_set
    theta = recording.carrier_angle
    phi = theta * gs.ring_teeth / gs.planet_teeth
    per = SAMPLES_PER_TOOTH * gs.planet_teeth
    turns = int((phi[-1] - phi[0]) // (2 * math.pi))
    grid = phi[0] + np.arange(turns * per) * (2 * math.pi / per)
    x = np.interp(grid, phi, recording["vibration"]).reshape(turns, per)
    at = np.interp(grid, phi, theta).reshape(turns, per) - math.radians(config.vibration.sensor_angle_deg)
    order = np.argsort(x, axis=0)
    x_sorted = np.take_along_axis(x, order, axis=0)
    out = {}
    for n, psi in enumerate(planet_positions(gs), start=1):
        w = np.take_along_axis(transmission_window(at + psi, 2 * math.pi / gs.n_planets), order, axis=0)
        cum = np.cumsum(w, axis=0)
        median = np.argmax(cum >= 0.5 * cum[-1], axis=0)  # weighted median over the turns
        avg = x_sorted[median, np.arange(per)]
        spec = np.fft.rfft(avg - avg.mean())
        spec[:: gs.planet_teeth] = 0.0
        out[n] = np.fft.irfft(spec, n=per)
    return out


def average_rms(averages: dict[int, np.ndarray]) -> dict[int, float]:
    """RMS of each planet's windowed average."""
    return {n: float(np.sqrt(np.mean(a * a))) for n, a in averages.items()}


def vibration_indicators(recording, config, averages: dict[int, np.ndarray]) -> dict[str, float]:
    """The classic vibration indicators of the ring transducer's channel: RMS, kurtosis and crest
    factor; with a carrier angle, the carrier-synchronous TSA's FM0, FM4, M6A, M8A, NA4, ER and
    each planet's windowed-average RMS (:func:`planet_averages`)."""
    from epicycle.signal import gear_indicators, ripple, tsa

    x = recording["vibration"]
    rp = ripple(x)
    out = {"RMS": rp.ac_rms, "kurtosis": rp.kurtosis, "crest factor": rp.crest_factor}
    theta = recording.carrier_angle
    if theta is not None:
        gs = config.gear_set
        ta = tsa(x, theta, samples_per_rev=max(256, 8 * gs.ring_teeth))
        out.update({f"TSA {k}": v for k, v in gear_indicators(ta, gs.ring_teeth).items()})
    if averages:
        out.update({f"planet {n} windowed RMS": v for n, v in average_rms(averages).items()})
    return out


def identify_planet_from_vibration(
    recording, config, averages: dict[int, np.ndarray]
) -> tuple[int | None, str]:
    """Which planet, from a ring-mounted transducer: the planet whose windowed average carries
    clearly the most non-mesh content (RMS ratio to the next at least ``PLANET_RATIO``)."""
    if not averages:
        return None, (
            f"not identified: the record covers {planet_turns(recording, config):.1f} planet turns "
            f"relative to the carrier; the windowed averages need at least {MIN_PLANET_TURNS}"
        )
    rms = average_rms(averages)
    ranked = sorted(rms, key=rms.get, reverse=True)
    ratio = rms[ranked[0]] / max(rms[ranked[1]], 1e-300)
    text = ", ".join(f"planet {n}: {rms[n] / rms[ranked[0]]:.2f}" for n in sorted(rms))
    if ratio >= PLANET_RATIO:
        return ranked[0], (
            f"identified from the vibration: planet {ranked[0]}'s windowed average (McFadden) holds "
            f"{ratio:.2f}× the non-mesh content of the next (relative RMS {text})"
        )
    return None, (
        f"not identified: no planet's windowed vibration average stands out (relative RMS {text}, "
        f"{PLANET_RATIO}× needed); it does not guess"
    )


def identify_planet(recording, at_speed, depth: float, chans: Sequence[str]) -> tuple[int | None, str]:
    """Which planet, from the mesh phase of the impacts in the currents (needs the carrier angle):
    :func:`epicycle.diagnosis.planet_phase.identify_planet_by_phase` with the equivalent spall of
    ``depth`` as the model's template."""
    return identify_planet_by_phase(recording, at_speed, depth, chans)
