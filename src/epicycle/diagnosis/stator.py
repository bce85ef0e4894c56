"""Diagnosis from the three stator currents of a permanent-magnet synchronous generator.

A record with ``stator_current_a``, ``stator_current_b`` and ``stator_current_c`` is turned into
the signal the diagnosis monitors and a carrier angle, before anything else:

* the current space vector (Park's vector, amplitude-invariant Clarke transform)
  ``i_α + j·i_β = ⅔·(i_a + a·i_b + a²·i_c)``, ``a = e^{j2π/3}``, rotates at the electrical
  frequency ``f_e = p·ω_g/2π``. Behind a converter that controls the currents in the rotor frame
  (:mod:`epicycle.dynamics.pmsg`), its magnitude follows the torque demand and carries little of
  the gears; its *phase* is the rotor's electrical angle plus the current angle, so the gears'
  torsional vibration at the generator phase-modulates it: the lines ``f_e ± k·f_fault`` of the
  phase currents. The monitored channel is its instantaneous frequency
  ``park_vector_frequency = (1/2π)·dφ/dt`` (Hz; φ the unwrapped phase, ``numpy.gradient``), the
  counterpart of a DC generator's current, which follows the speed.
* the same phase is a free tacho: ``θ_c = φ/(p·G·r_out)`` with ``G = generator.gear_ratio`` and
  ``r_out`` the output member's speed over the carrier's (``1 + Z_r/Z_s`` when the carrier drives).
  Its zero is arbitrary (the current angle, and which of the ``p·G·r_out`` electrical turns per
  carrier turn the record starts in), as a multi-pulse tacho's: it places lines, not planets. A
  record that has its own carrier angle keeps it.

The model side is the same transform of the simulated phase currents
(:func:`stator_signals`), so the healthy baseline and the severity fit read what the record reads.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from epicycle.errors import DataError

#: The phase-current channels of a PMSG record, and the channel the diagnosis monitors.
STATOR_PHASES = ("stator_current_a", "stator_current_b", "stator_current_c")
STATOR_SIGNAL = "park_vector_frequency"
ANGLE_SOURCE = "electrical angle of the stator currents"


def park_vector(ia: np.ndarray, ib: np.ndarray, ic: np.ndarray) -> np.ndarray:
    """The current space vector ``i_α + j·i_β`` of three phase currents (amplitude-invariant).

    Examples
    --------
    >>> th = np.linspace(0.0, 6.0, 7)
    >>> i = [np.cos(th - k * 2 * np.pi / 3) for k in range(3)]
    >>> bool(np.allclose(park_vector(*i), np.exp(1j * th)))
    True
    """
    alpha = (2.0 * ia - ib - ic) / 3.0
    beta = (ib - ic) / math.sqrt(3.0)
    return alpha + 1j * beta


def phase_current_noise(
    phases: dict[str, np.ndarray], snr_db: float, rng: np.random.Generator
) -> dict[str, np.ndarray]:
    """The phase currents ``phases`` with white Gaussian noise added to each, the noise's power
    ``snr_db`` below that phase's own power (its mean square over the record, the fundamental's
    ``Î²/2`` for a steady current), over the record's whole band ``0…fs/2``. This is the
    signal-to-noise ratio of a current record: noise relative to the phase current, not to a
    signal derived from it.

    Examples
    --------
    >>> i_a = np.cos(np.arange(100_000) * 0.3)
    >>> noisy = phase_current_noise({"stator_current_a": i_a}, 20.0, np.random.default_rng(0))
    >>> float(round(10 * np.log10(np.mean(i_a**2) / np.mean((noisy["stator_current_a"] - i_a) ** 2)), 1))
    20.0
    """
    scale = 10 ** (-snr_db / 20)
    return {
        k: x + rng.normal(scale=scale * math.sqrt(float(np.mean(np.square(x)))), size=x.size)
        for k, x in phases.items()
    }


def stator_signals(
    phases: tuple[np.ndarray, np.ndarray, np.ndarray], fs: float
) -> tuple[np.ndarray, np.ndarray]:
    """The monitored signal (instantaneous frequency of Park's vector, Hz) and its unwrapped
    phase (rad) from the three phase currents sampled at ``fs``."""
    phase = np.unwrap(np.angle(park_vector(*phases)))
    return np.gradient(phase) * (fs / (2 * math.pi)), phase


def generator_turns_per_carrier_turn(config) -> float:
    """``G·r_out``: mechanical revolutions of the generator per carrier revolution (``r_out`` the
    stage's sun-to-carrier ratio when the carrier drives, else 1)."""
    from epicycle.gears.kinematics import speed_ratio

    gs = config.gear_set
    r_out = speed_ratio(gs.sun_teeth, gs.ring_teeth) if config.model.drive == "carrier" else 1.0
    return config.generator.gear_ratio * r_out


def electrical_turns_per_carrier_turn(config) -> float:
    """``p·G·r_out``: electrical revolutions of the generator per carrier revolution."""
    return config.generator.pole_pairs * generator_turns_per_carrier_turn(config)


def is_stator_record(recording) -> bool:
    """Whether ``recording`` holds a PMSG's three phase currents."""
    return any(name in recording.channels for name in STATOR_PHASES)


def stator_record(recording, config):
    """``recording`` with its three phase currents replaced by :data:`STATOR_SIGNAL` and, unless it
    has one, the carrier angle from their electrical angle (see the module text).

    Raises
    ------
    DataError
        When a phase is missing, or the configuration's generator is not a PMSG.
    """
    missing = [name for name in STATOR_PHASES if name not in recording.channels]
    if missing:
        raise DataError(
            f"{recording.source}: stator currents need all three phases; missing {', '.join(missing)}",
            parameter="channels",
        )
    if config.generator.kind != "pmsg" or not config.generator.enabled:
        raise DataError(
            f"{recording.source}: stator currents, but the configuration's generator is not a PMSG "
            "(generator.kind = 'pmsg')",
            parameter="channels",
        )
    signal, phase = stator_signals(tuple(recording.channels[k] for k in STATOR_PHASES), recording.fs)
    channels = {k: v for k, v in recording.channels.items() if k not in STATOR_PHASES}
    channels[STATOR_SIGNAL] = signal
    if recording.carrier_angle is not None:
        return replace(recording, channels=channels)
    if not phase[-1] > phase[0]:
        raise DataError(
            f"{recording.source}: the stator currents' space vector does not turn forwards "
            "(phase order a-b-c expected)",
            parameter="channels",
        )
    angle = (phase - phase[0]) / electrical_turns_per_carrier_turn(config)
    return replace(recording, channels=channels, carrier_angle=angle, angle_source=ANGLE_SOURCE)


def model_channels(result, channels) -> dict[str, np.ndarray]:
    """The requested channels of a simulation ``result``, :data:`STATOR_SIGNAL` computed from
    its phase currents as a record's is."""
    out = {}
    for name in channels:
        if name == STATOR_SIGNAL:
            out[name] = stator_signals(tuple(result[k] for k in STATOR_PHASES), result.fs)[0]
        else:
            out[name] = result[name]
    return out
