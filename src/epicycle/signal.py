"""Signal analysis on arrays: spectra and line amplitudes.

Pure functions, ``array_like`` in, ``ndarray`` out, conventions stated in each docstring.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike


def amplitude_spectrum(x: ArrayLike, fs: float, window: str = "hann") -> tuple[np.ndarray, np.ndarray]:
    """One-sided amplitude spectrum, mean removed.

    Scaling: a sinusoid ``A·cos(2πf₀t)`` centred on a bin shows peak amplitude ``A`` (scipy's
    ``"spectrum"`` scaling gives the line power ``A²/2``; this returns ``sqrt(2·P)``).

    Parameters
    ----------
    x : array_like
        Real signal.
    fs : float
        Sample rate, Hz.
    window : str
        Any window scipy.signal.get_window accepts.

    Returns
    -------
    f, a : ndarray
        Frequencies (Hz) and amplitudes (units of x).

    Examples
    --------
    >>> t = np.arange(4000) / 1000.0
    >>> f, a = amplitude_spectrum(3.0 * np.cos(2 * np.pi * 50 * t), 1000.0)
    >>> round(float(f[np.argmax(a)]), 1), round(float(a.max()), 3)
    (50.0, 3.0)
    """
    from scipy.signal import periodogram

    f, pxx = periodogram(np.asarray(x, dtype=float), fs=fs, window=window, detrend="constant",
                         scaling="spectrum")
    return f, np.sqrt(2.0 * pxx)


def amplitude_at(x: ArrayLike, fs: float, freq: float, search_bins: int = 2) -> float:
    """Amplitude of the line nearest ``freq``: the largest Hann-window amplitude within
    ``±search_bins`` bins (a line between bins loses at most 1.4 dB with the Hann window).

    Examples
    --------
    >>> t = np.arange(5000) / 1000.0
    >>> x = 2.0 * np.sin(2 * np.pi * 33.3 * t) + 0.5 * np.sin(2 * np.pi * 120 * t)
    >>> round(amplitude_at(x, 1000.0, 120.0), 2)
    0.5
    """
    f, a = amplitude_spectrum(x, fs)
    i = int(np.argmin(np.abs(f - freq)))
    lo, hi = max(i - search_bins, 0), min(i + search_bins + 1, f.size)
    return float(a[lo:hi].max())
