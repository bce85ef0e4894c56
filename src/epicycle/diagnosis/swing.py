"""Slow operating swings of a drive: the profile a speed set point or an input torque follows in
the varying-speed studies and benchmarks, the model inputs that apply it, and what it does to a
record (the carrier-speed swing, the ripple about the moving operating point)."""

from __future__ import annotations

from typing import Any

import numpy as np

from epicycle.errors import ConfigError
from epicycle.io import ModelInputs

SWING_HZ = ((0.03, 0.06), (0.06, 0.1))  # frequency ranges of the swing's two sines, Hz


def swing_profile(
    rng: np.random.Generator, duration: float, variation: float, *, centred: bool = True
) -> tuple[np.ndarray, np.ndarray]:
    """A slow operating swing: times (s) and the factor ``1 + variation·s(t)`` on
    ``[0, duration + 1]`` s, 20 points a second.

    ``s`` is two sines with random phases, at a frequency drawn in 0.03–0.06 Hz and one in
    0.06–0.1 Hz (half as strong): a wind turbine's or a test rig's slow load changes. With
    ``centred`` it is scaled to span exactly −1…1 over the record ``[0, duration]`` (the speed
    swings by ±variation about the configured one within the record, however short); otherwise it
    is divided by its largest magnitude over the table (peak ±variation; in a record shorter than
    the swing's period the span may be one-sided). The same ``rng`` state gives the same shape for
    every ``variation``.

    Examples
    --------
    >>> t, f = swing_profile(np.random.default_rng(0), 14.0, 0.08)
    >>> inside = f[t <= 14.0]
    >>> round(float(inside.min()), 6), round(float(inside.max()), 6)
    (0.92, 1.08)
    """
    t = np.linspace(0.0, duration + 1.0, int(20 * (duration + 1)) + 1)
    f1, f2 = rng.uniform(*SWING_HZ[0]), rng.uniform(*SWING_HZ[1])
    shape = np.sin(2 * np.pi * f1 * t + rng.uniform(0, 2 * np.pi)) + 0.5 * np.sin(
        2 * np.pi * f2 * t + rng.uniform(0, 2 * np.pi)
    )
    if centred:
        inside = shape[t <= duration]
        lo, hi = float(inside.min()), float(inside.max())
        shape = (2 * shape - (hi + lo)) / (hi - lo)
    else:
        shape = shape / np.abs(shape).max()
    return t, 1.0 + variation * shape


def swing_inputs(config, t: np.ndarray, factor: np.ndarray) -> tuple[Any, ModelInputs]:
    """``config`` and the model inputs that make its drive follow ``factor`` (a
    :func:`swing_profile`) times the configured level: the speed set point of a controlled drive
    (``controller.set_point`` · factor), else the input torque (``motor.torque`` · factor).

    Raises
    ------
    ConfigError
        When the drive follows a file (``set_point_file``, ``torque_file``) or has no level to
        scale (a set point or torque of 0).
    """
    if config.controller.enabled:
        w = config.controller.set_point
        if config.controller.set_point_file is not None or w <= 0:
            raise ConfigError(
                "a speed swing scales a constant controller.set_point (> 0, no set_point_file)",
                parameter="controller.set_point",
            )
        return config.with_overrides({"controller.set_point": 0.0}), ModelInputs(
            set_point_series=(t, w * factor)
        )
    torque = config.motor.torque
    if config.motor.torque_file is not None or torque == 0:
        raise ConfigError(
            "a torque swing scales a constant motor.torque (≠ 0, no torque_file)", parameter="motor.torque"
        )
    return config.with_overrides({"motor.torque": 0.0}), ModelInputs(torque_series=(t, torque * factor))


def ripple_rms(x: np.ndarray, fs: float, cut_hz: float) -> float:
    """RMS of ``x`` above ``cut_hz``: the ripple of a current about its slowly varying operating
    point (the record detrended, high-passed by a zero-phase Butterworth filter, scipy.signal,
    and ``1/cut_hz`` s at each end, the filter's transients, left out when the record is long
    enough). At constant speed it is the AC RMS.

    Examples
    --------
    >>> t = np.arange(20000) / 1000.0
    >>> x = 5 + 2 * np.sin(2 * np.pi * 0.05 * t) + np.sin(2 * np.pi * 40 * t)
    >>> round(ripple_rms(x, 1000.0, 1.0), 3)  # the 40 Hz ripple's RMS, not the slow swing's
    0.707
    """
    from scipy.signal import butter, detrend, sosfiltfilt

    y = sosfiltfilt(butter(4, cut_hz, "highpass", fs=fs, output="sos"), detrend(np.asarray(x, dtype=float)))
    edge = int(fs / cut_hz)
    return float(np.std(y[edge:-edge] if y.size > 4 * edge else y))


def carrier_swing(angle: np.ndarray, fs: float, tracking_hz: float) -> float:
    """Half the range of the carrier speed over its mean, the speed followed to ``tracking_hz``
    (what the angle-domain resampling follows: :func:`epicycle.signal.orders.smooth_angle`).

    Examples
    --------
    >>> t = np.arange(20000) / 1000.0
    >>> angle = 2 * np.pi * (t - 0.08 / (2 * np.pi * 0.05) * np.cos(2 * np.pi * 0.05 * t))
    >>> round(carrier_swing(angle, 1000.0, 0.5), 3)  # speed 1 ± 0.08 rev/s
    0.08
    """
    from epicycle.signal.orders import smooth_angle, speed_profile

    speed = speed_profile(smooth_angle(angle, fs, tracking_hz), fs)
    return float(0.5 * np.ptp(speed) / np.mean(speed))
