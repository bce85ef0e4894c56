"""Vibration at a transducer fixed on the ring: the ring-mesh forces seen through a moving path.

A torsional model has no housing, but it has what a ring-mounted accelerometer hears: a fixed ring
is held by exactly the ring–planet mesh forces. (A torsional ring also feels its support's torque,
which acts on the whole circumference and is left out: the channel uses the mesh forces.)
Each planet's ring-mesh force reaches the transducer along a path whose length changes as the
carrier turns the planet past it. Following McFadden & Smith (1985), that path is a window
``w(Δ)`` of the planet's angular distance ``Δ_n = θ_c + ψ_n − θ_r − θ_t`` to the transducer at
``θ_t`` (all angles absolute, in the sense of the input rotation)::

    v(t) = Σ_n w(Δ_n(t)) · (F_rn(t) − F̄_rn)

with ``F̄_rn`` the mean ring-mesh force of the record (a fixed accelerometer does not see static
load). The window is a Hann lobe of angular span ``S`` centred on the transducer,
``w(Δ) = cos²(π·Δ/S)`` for ``|Δ| < S/2`` (``Δ`` wrapped to ``(−π, π]``), and 0 elsewhere; with
``S = 2π`` it is ``(1 + cos Δ)/2``. The output is a force (N); a housing below its first resonance
responds with an acceleration proportional to it, so for diagnosis the units do not matter.

Consequences that the tests check (McFadden & Smith 1985; physics-notes §6): for identical, equally
spaced planets with sequential mesh phasing the spectrum holds only lines at multiples of ``N·f_c``;
if ``N`` does not divide ``Z_r`` the mesh line ``Z_r·f_c`` vanishes and the strongest line of the
first mesh harmonic is the multiple of ``N·f_c`` nearest to it. A defect on one planet is heard
loudest while that planet passes the transducer, which tells the planets apart even where the
currents cannot (:mod:`epicycle.diagnosis`).

References: P.D. McFadden, J.D. Smith 1985, "An explanation for the asymmetry of the modulation
sidebands about the tooth meshing frequency in epicyclic gear vibration", Proc. IMechE C
199:65-70; M. Inalpolat, A. Kahraman 2009, "A theoretical and experimental investigation of
modulation sidebands of planetary gear sets", J. Sound Vib. 323:677-696.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike


def transmission_window(delta: ArrayLike, span: float = 2 * math.pi) -> np.ndarray:
    """Hann transmission window of a planet at angular distance ``delta`` from the transducer.

    Parameters
    ----------
    delta : array_like
        Angle from the transducer to the planet, rad (any range: it is wrapped to ``(−π, π]``).
    span : float
        Angular span of the window, rad, in ``(0, 2π]``.

    Returns
    -------
    ndarray
        ``cos²(π·Δ/span) = (1 + cos(2π·Δ/span))/2`` inside the span, 0 outside; 1 at the
        transducer.

    Examples
    --------
    >>> import numpy as np
    >>> transmission_window(np.array([0.0, np.pi / 2, np.pi]))
    array([1. , 0.5, 0. ])
    >>> # three equally spaced planets: the windows sum to a constant (N/2 for span 2π)
    >>> th = np.linspace(0, 2 * np.pi, 7)
    >>> bool(np.allclose(sum(transmission_window(th + 2 * np.pi * n / 3) for n in range(3)), 1.5))
    True
    """
    if not 0 < span <= 2 * math.pi:
        raise ValueError(f"span must be in (0, 2π] rad (got {span})")
    d = np.asarray(delta, dtype=float)
    if span == 2 * math.pi:
        return 0.5 * (1.0 + np.cos(d))  # periodic: no wrapping needed
    d = np.mod(d + math.pi, 2 * math.pi) - math.pi
    return np.where(np.abs(d) < span / 2, 0.5 * (1.0 + np.cos(2 * math.pi * d / span)), 0.0)


def ring_sensor_signal(
    carrier_angle: ArrayLike,
    ring_forces: ArrayLike,
    positions: ArrayLike,
    sensor_angle: float = 0.0,
    span: float = 2 * math.pi,
    ring_angle: ArrayLike | None = None,
    mean_forces: ArrayLike | None = None,
) -> np.ndarray:
    """The dynamic ring-mesh force a transducer fixed on the ring sees (see the module text).

    Parameters
    ----------
    carrier_angle : array_like, shape (T,)
        Absolute carrier angle θ_c, rad.
    ring_forces : array_like, shape (N, T)
        Ring-mesh force of each planet, N.
    positions : array_like, shape (N,)
        Planet positions ψ_n on the carrier at θ_c = 0, rad.
    sensor_angle : float
        Transducer position θ_t on the ring, rad, from planet 1's position at θ_c = 0.
    span : float
        Angular span of the transmission window, rad (see :func:`transmission_window`).
    ring_angle : array_like, shape (T,), optional
        Ring angle θ_r (torsional ring); default 0.
    mean_forces : array_like, shape (N,), optional
        The mean ring-mesh force ``F̄_rn`` of each planet over the whole record, N (default: the
        mean of ``ring_forces``). Given, the signal of any stretch of a record is that stretch of
        the whole record's signal: the window is a function of each sample's own angles only.

    Returns
    -------
    ndarray, shape (T,)
        ``Σ_n w(θ_c + ψ_n − θ_r − θ_t)·(F_rn − mean F_rn)``, N.

    Examples
    --------
    Equal, equally phased forces with no fluctuation give no vibration at all:

    >>> import numpy as np
    >>> th = np.linspace(0, 4 * np.pi, 200)
    >>> F = np.full((3, 200), 850.0)
    >>> float(np.abs(ring_sensor_signal(th, F, 2 * np.pi * np.arange(3) / 3)).max())
    0.0
    """
    th = np.asarray(carrier_angle, dtype=float)
    f = np.atleast_2d(np.asarray(ring_forces, dtype=float))
    psi = np.asarray(positions, dtype=float)
    if f.shape != (psi.size, th.size):
        raise ValueError(f"ring_forces must have shape ({psi.size}, {th.size}) (got {f.shape})")
    rel = th - (0.0 if ring_angle is None else np.asarray(ring_angle, dtype=float)) - sensor_angle
    w = transmission_window(rel[None, :] + psi[:, None], span)
    mean = f.mean(axis=1) if mean_forces is None else np.asarray(mean_forces, dtype=float)
    if mean.shape != (psi.size,):
        raise ValueError(f"mean_forces must have shape ({psi.size},) (got {mean.shape})")
    return np.sum(w * (f - mean[:, None]), axis=0)
