"""The operating point of a record: its carrier frequency."""

from __future__ import annotations

import math

import numpy as np

from epicycle.errors import DataError
from epicycle.signal import psd


def estimate_carrier_hz(recording, config) -> tuple[float, str]:
    """Carrier frequency (Hz) of ``recording`` and how it was found.

    From the carrier angle when the record has one (its least-squares slope over the record: end
    points alone carry the angle's noise and glitches); else from the strongest line of the summed
    current spectra within ±20 % of the nominal mesh line that reaches the rotational response (the
    lowest mesh harmonic ``l`` with ``l·Z_s ≡ 0 mod N``), refined by a parabola through the log
    powers of its bin and the two neighbours.

    Raises
    ------
    DataError
        Without a carrier angle and without ``model.nominal_input_speed``; when every channel is
        constant; when the sample rate does not reach the mesh line.
    """
    from epicycle.dynamics.nominal import report
    from epicycle.gears.kinematics import rotational_harmonics

    if recording.carrier_angle is not None:
        a = recording.carrier_angle
        slope = np.polyfit(np.arange(a.size) / recording.fs, a, 1)[0]  # rad/s, least squares
        return float(slope / (2 * math.pi)), "carrier angle"
    if config.nominal_input_speed is None:
        raise DataError(
            f"{recording.source}: no carrier angle and no nominal speed in the configuration "
            "to search the mesh line (set model.nominal_input_speed)"
        )
    f_m_nom = report(config).frequencies_hz["mesh"]
    gs = config.gear_set
    harm = (rotational_harmonics(gs.sun_teeth, gs.n_planets, 6) or [1])[0]
    f, p = np.zeros(1), np.zeros(1)
    for x in recording.channels.values():
        if np.ptp(x) > 0:
            fi, pi = psd(x, recording.fs)
            f, p = fi, (pi if p.size == 1 else p + pi)
    if p.size == 1:
        raise DataError(f"{recording.source}: every selected channel is constant")
    band = (f > 0.8 * harm * f_m_nom) & (f < 1.2 * harm * f_m_nom)
    if not band.any():
        raise DataError(f"{recording.source}: sample rate too low for the mesh frequency {f_m_nom:.4g} Hz")
    k = np.flatnonzero(band)[np.argmax(p[band])]
    if 0 < k < p.size - 1:  # parabolic refinement on log power
        y0, y1, y2 = np.log(p[k - 1 : k + 2] + 1e-300)
        k = k + 0.5 * (y0 - y2) / (y0 - 2 * y1 + y2)
    f_line = float(k * (f[1] - f[0]))
    return f_line / harm / gs.ring_teeth, f"mesh line ×{harm} of the currents"
