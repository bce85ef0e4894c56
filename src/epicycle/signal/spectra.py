"""Spectra of real signals: power spectra, amplitude spectra, line amplitudes, band power, sidebands.

Pure functions, ``array_like`` in, ``ndarray`` or a small result object out. Spectral estimation
uses :func:`scipy.signal.periodogram` and :func:`scipy.signal.welch`.

Scalings used throughout: ``"density"`` is a one-sided power spectral density (units²/Hz, so that
``Σ P·Δf`` is the mean-square value); ``"spectrum"`` is the one-sided power per line (units²), in
which a sinusoid of amplitude A shows ``A²/2``; amplitudes are peak values, ``A = sqrt(2·P)``.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

MIN_SAMPLES = 8  # shortest signal any function here accepts


def as_signal(x: ArrayLike, name: str = "x") -> np.ndarray:
    """``x`` as a validated 1-D float signal.

    Parameters
    ----------
    x : array_like
        The samples.
    name : str
        What to call ``x`` in an error message.

    Returns
    -------
    ndarray
        ``x`` as a 1-D float array.

    Raises
    ------
    ValueError
        If ``x`` is not 1-D, holds fewer than ``MIN_SAMPLES`` (8) samples, or holds NaN or inf.

    Examples
    --------
    >>> as_signal([0, 1, 0, -1] * 2)
    array([ 0.,  1.,  0., -1.,  0.,  1.,  0., -1.])
    """
    a = np.asarray(x, dtype=float)
    if a.ndim != 1 or a.size < MIN_SAMPLES:
        raise ValueError(f"{name} must be a 1-D signal of at least 8 samples (got shape {a.shape})")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} contains NaN or infinite values")
    return a


def _signals(x: ArrayLike, axis: int) -> np.ndarray:
    """``x`` as float signals along ``axis`` (at least 8 samples, all finite)."""
    a = np.asarray(x, dtype=float)
    if a.ndim == 1:
        return as_signal(a)
    if a.ndim == 0 or not -a.ndim <= axis < a.ndim or a.shape[axis] < MIN_SAMPLES:
        raise ValueError(f"x must hold signals of at least 8 samples along axis {axis} (got shape {a.shape})")
    if not np.all(np.isfinite(a)):
        raise ValueError("x contains NaN or infinite values")
    return a


def spectral_lobe(p: np.ndarray, peak: int, lo_limit: int = 0) -> tuple[int, int]:
    """Bins of the spectral lobe around bin ``peak``: outwards while the spectrum keeps decreasing.

    Parameters
    ----------
    p : ndarray
        A one-sided power spectrum (any scaling).
    peak : int
        Bin the lobe is centred on.
    lo_limit : int
        Lowest bin the lobe may reach.

    Returns
    -------
    lo, hi : int
        First and last bin of the lobe (inclusive).

    Examples
    --------
    >>> spectral_lobe(np.array([5.0, 1.0, 2.0, 9.0, 4.0, 3.0, 6.0]), 3)
    (1, 5)
    """
    lo = peak
    while lo - 1 >= lo_limit and p[lo - 1] < p[lo]:
        lo -= 1
    hi = peak
    while hi + 1 < p.size and p[hi + 1] < p[hi]:
        hi += 1
    return lo, hi


def psd(
    x: ArrayLike,
    fs: float,
    method: str = "periodogram",
    window: str | tuple = "hann",
    nperseg: int | None = None,
    scaling: str = "density",
    detrend: str | bool = "constant",
    axis: int = -1,
) -> tuple[np.ndarray, np.ndarray]:
    """One-sided power spectrum by the (modified) periodogram or Welch's method.

    Convention: ``"density"`` in units²/Hz (``Σ P·Δf`` is the mean square; Parseval holds exactly
    with the rectangular window), ``"spectrum"`` in units² per line (a sinusoid of amplitude A
    shows ``A²/2``).

    Parameters
    ----------
    x : array_like
        Real signal(s), at least 8 samples along ``axis``.
    fs : float
        Sample rate, Hz.
    method : {"periodogram", "welch"}
        Periodogram of the whole record, or Welch averaging of ``nperseg``-sample segments (50 %
        overlap; default ``nperseg`` = record/8).
    window : str or tuple
        Any window :func:`scipy.signal.get_window` accepts.
    nperseg : int, optional
        Welch segment length, samples.
    scaling : {"density", "spectrum"}
        Units²/Hz, or units² per line (see the module docstring).
    detrend : str or False
        Passed to scipy ("constant" removes the mean).
    axis : int
        Axis of ``x`` along which time runs.

    Returns
    -------
    f : ndarray
        Frequencies, Hz.
    p : ndarray
        Power at each frequency, along ``axis``.

    Raises
    ------
    ValueError
        If ``method`` is unknown or ``x`` is too short or not finite.

    Examples
    --------
    Parseval: with a rectangular window the density integrates to the variance.

    >>> rng = np.random.default_rng(0)
    >>> x = rng.normal(size=4096)
    >>> f, p = psd(x, 100.0, window="boxcar")
    >>> round(float(np.sum(p) * (f[1] - f[0]) / np.var(x)), 2)
    1.0
    """
    from scipy import signal as ss

    a = _signals(x, axis)
    if method == "periodogram" and scaling == "density" and _hashable(window):  # its set-up kept
        n = a.shape[axis]
        sft = _periodogram(n, float(fs), window)
        p = sft.spectrogram(a, detr=detrend or None, p0=0, p1=1, k_offset=n // 2, axis=axis)
        return sft.f.copy(), np.take(p, 0, axis=-1)
    if method == "periodogram":
        return ss.periodogram(a, fs=fs, window=window, detrend=detrend, scaling=scaling, axis=axis)
    if method == "welch":
        seg = nperseg or max(a.shape[axis] // 8, 8)
        return ss.welch(a, fs=fs, window=window, nperseg=seg, detrend=detrend, scaling=scaling, axis=axis)
    raise ValueError(f"method must be 'periodogram' or 'welch' (got {method!r})")


def _hashable(window) -> bool:
    try:
        hash(window)
    except TypeError:  # a window given with a list of parameters
        return False
    return True


@functools.lru_cache(maxsize=8)
def _periodogram(n: int, fs: float, window: str | tuple):
    """The one-segment :class:`scipy.signal.ShortTimeFFT` that :func:`scipy.signal.periodogram`
    builds on each call ("density" scaling), built once per length, rate and window: building it
    (the window, and its PSD factor summed in a Python loop) took 3× the FFT of a 60 s record."""
    from scipy import signal as ss

    return ss.ShortTimeFFT(ss.get_window(window, n), hop=n, fs=fs, fft_mode="onesided2X", scale_to="psd")


def amplitude_spectrum(
    x: ArrayLike, fs: float, window: str | tuple = "hann", axis: int = -1
) -> tuple[np.ndarray, np.ndarray]:
    """One-sided peak-amplitude spectrum, mean removed: ``sqrt(2·P)`` of the ``"spectrum"`` scaling.

    Convention: a sinusoid ``A·cos(2πf₀t)`` centred on a bin shows amplitude ``A``; between bins
    the window's scalloping loss applies (use :func:`amplitude_at` for a leakage-corrected value).

    Parameters
    ----------
    x : array_like
        Real signal(s), at least 8 samples along ``axis``.
    fs : float
        Sample rate, Hz.
    window : str or tuple
        Any window :func:`scipy.signal.get_window` accepts.
    axis : int
        Axis of ``x`` along which time runs.

    Returns
    -------
    f : ndarray
        Frequencies, Hz.
    a : ndarray
        Peak amplitude at each frequency (units of ``x``), along ``axis``.

    Examples
    --------
    >>> t = np.arange(4000) / 1000.0
    >>> f, a = amplitude_spectrum(3.0 * np.cos(2 * np.pi * 50 * t), 1000.0)
    >>> round(float(f[np.argmax(a)]), 1), round(float(a.max()), 3)
    (50.0, 3.0)
    """
    f, p = psd(x, fs, window=window, scaling="spectrum", axis=axis)
    return f, np.sqrt(2.0 * p)


def _line_amplitude(f: np.ndarray, p: np.ndarray, freq: float, search_bins: int) -> float:
    df = f[1] - f[0]
    i = int(np.argmin(np.abs(f - freq)))
    lo, hi = max(i - search_bins, 1), min(i + search_bins + 1, f.size)
    peak = lo + int(np.argmax(p[lo:hi]))
    a, b = spectral_lobe(p, peak, lo_limit=1)
    return float(np.sqrt(2.0 * np.sum(p[a : b + 1]) * df))


def amplitude_at(
    x: ArrayLike, fs: float, freq: float, window: str | tuple = "hann", search_bins: int = 1
) -> float:
    """Peak amplitude of the line nearest ``freq``, corrected for leakage.

    Convention: the largest bin within ``±search_bins`` of ``freq`` is taken as the line; its power
    is summed over that bin's spectral lobe (outwards while the density decreases) so a line
    between two bins loses nothing to scalloping: ``A = sqrt(2·Σ P·Δf)``. Use a record that
    resolves neighbouring lines (their separation should exceed the window's main lobe, 4 bins for
    Hann).

    Parameters
    ----------
    x : array_like
        Real 1-D signal.
    fs : float
        Sample rate, Hz.
    freq : float
        Frequency of the line, Hz.
    window : str or tuple
        Any window :func:`scipy.signal.get_window` accepts.
    search_bins : int
        How many bins either side of ``freq`` the line's peak may lie.

    Returns
    -------
    float
        Peak amplitude of the line (units of ``x``).

    Examples
    --------
    A line between bins (33.3 Hz with 0.2 Hz bins) keeps its amplitude:

    >>> t = np.arange(5000) / 1000.0
    >>> x = 2.0 * np.sin(2 * np.pi * 33.3 * t) + 0.5 * np.sin(2 * np.pi * 120 * t)
    >>> round(amplitude_at(x, 1000.0, 33.3), 3), round(amplitude_at(x, 1000.0, 120.0), 3)
    (2.0, 0.5)
    """
    f, p = psd(as_signal(x), fs, window=window, scaling="density")
    return _line_amplitude(f, p, freq, search_bins)


def band_power(x: ArrayLike, fs: float, f_lo: float, f_hi: float, window: str | tuple = "hann") -> float:
    """Mean-square power of ``x`` in the band ``f_lo ≤ f ≤ f_hi``: ``Σ PSD·Δf``.

    Parameters
    ----------
    x : array_like
        Real 1-D signal.
    fs : float
        Sample rate, Hz.
    f_lo, f_hi : float
        Band edges, Hz (both included).
    window : str or tuple
        Any window :func:`scipy.signal.get_window` accepts.

    Returns
    -------
    float
        Power in the band, units² (mean square).

    Examples
    --------
    >>> t = np.arange(10000) / 1000.0
    >>> x = np.cos(2 * np.pi * 50 * t) + 0.1 * np.cos(2 * np.pi * 200 * t)
    >>> round(band_power(x, 1000.0, 40, 60), 4), round(band_power(x, 1000.0, 150, 250), 4)
    (0.5, 0.005)
    """
    f, p = psd(as_signal(x), fs, window=window, scaling="density")
    band = (f >= f_lo) & (f <= f_hi)
    return float(np.sum(p[band]) * (f[1] - f[0]))


@dataclass(frozen=True)
class SidebandFamily:
    """Line amplitudes at ``l·carrier ± k·spacing`` for each harmonic l and order k.

    ``amplitudes[i, j]`` belongs to ``harmonics[i]`` and ``orders[j]`` (order 0 = the carrier line).
    """

    carrier_hz: float
    spacing_hz: float
    harmonics: np.ndarray
    orders: np.ndarray
    frequencies: np.ndarray
    amplitudes: np.ndarray

    @property
    def sideband_power(self) -> float:
        """Σ A²/2 over all sidebands (order ≠ 0), units²."""
        mask = self.orders != 0
        return float(np.sum(self.amplitudes[:, mask] ** 2) / 2)


def sideband_family(
    x: ArrayLike,
    fs: float,
    carrier_hz: float,
    spacing_hz: float,
    harmonics: tuple[int, ...] = (1, 2, 3),
    n_orders: int = 3,
    window: str | tuple = "hann",
) -> SidebandFamily:
    """Amplitudes of the sideband family ``l·f_carrier + k·f_spacing``.

    Convention: each line's amplitude as :func:`amplitude_at` measures it on the line's own bin
    (no search), ``k = −n_orders … n_orders`` for each carrier harmonic l; lines at negative
    frequency or above Nyquist are NaN.

    Parameters
    ----------
    x : array_like
        Real 1-D signal.
    fs : float
        Sample rate, Hz.
    carrier_hz : float
        The carrier (e.g. the mesh frequency), Hz.
    spacing_hz : float
        The sideband spacing (e.g. a defect frequency), Hz.
    harmonics : tuple of int
        Carrier harmonics l.
    n_orders : int
        Sideband orders each side of every harmonic.
    window : str or tuple
        Any window :func:`scipy.signal.get_window` accepts.

    Returns
    -------
    SidebandFamily

    Examples
    --------
    Amplitude modulation of a 100 Hz carrier at 7 Hz gives sidebands of m/2:

    >>> t = np.arange(20000) / 2000.0
    >>> x = (1 + 0.2 * np.cos(2 * np.pi * 7 * t)) * np.cos(2 * np.pi * 100 * t)
    >>> fam = sideband_family(x, 2000.0, 100.0, 7.0, harmonics=(1,), n_orders=1)
    >>> np.round(fam.amplitudes, 3).tolist()
    [[0.1, 1.0, 0.1]]
    """
    orders = np.arange(-n_orders, n_orders + 1)
    harm = np.asarray(harmonics, dtype=int)
    freqs = harm[:, None] * carrier_hz + orders[None, :] * spacing_hz
    amps = np.full(freqs.shape, np.nan)
    f, p = psd(as_signal(x), fs, window=window, scaling="density")
    for idx, fr in np.ndenumerate(freqs):
        if 0 < fr < fs / 2:
            amps[idx] = _line_amplitude(f, p, float(fr), 0)
    return SidebandFamily(carrier_hz, spacing_hz, harm, orders, freqs, amps)
