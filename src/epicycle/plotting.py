"""Matplotlib figures: they receive data, return a :class:`matplotlib.figure.Figure`, and never
switch the backend (figures are built with the object-oriented API, without pyplot, so a notebook
keeps its own backend and no figure stays registered in pyplot's global state).

:func:`save_figure` writes a figure atomically (temporary file, then rename).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from epicycle.errors import DataError
from epicycle.io import FIGURE_FORMATS, atomic_write
from epicycle.signal import MIN_SAMPLES, amplitude_spectrum


def new_figure(width: float, height: float) -> Figure:
    """An empty figure (inches), not registered with pyplot."""
    return Figure(figsize=(width, height))


def save_figure(fig: Figure, path: str | Path, dpi: int = 120) -> Path:
    """Write ``fig`` to ``path``, atomically, in the format its extension names (``.png``,
    ``.svg``, ``.pdf``, ``.jpg``); returns the path.

    Raises
    ------
    DataError
        For any other extension (before anything is rendered), or a file that cannot be written.
    """
    path = Path(path)
    fmt = FIGURE_FORMATS.get(path.suffix.lower())
    if fmt is None:
        what = f"cannot write a figure as {path.suffix!r}" if path.suffix else "no extension names the format"
        raise DataError(f"{path}: {what} (use {', '.join(FIGURE_FORMATS)})")
    return atomic_write(path, lambda tmp: fig.savefig(tmp, dpi=dpi, format=fmt))


def channels_figure(
    time: np.ndarray,
    channels: Mapping[str, np.ndarray],
    fs: float,
    kind: str = "time",
    fmax: float | None = None,
    title: str = "",
) -> Figure:
    """One axis per channel: time traces (``kind="time"``) or amplitude spectra (``"spectrum"``,
    :func:`epicycle.signal.amplitude_spectrum`) of the samples given.

    Parameters
    ----------
    time : ndarray
        Sample times, s.
    channels : mapping of str to ndarray
        Channel name to samples (same length as ``time``).
    fs : float
        Sample rate, Hz.
    kind : {"time", "spectrum"}
    fmax : float, optional
        Upper frequency limit of spectra, Hz.
    title : str
        Figure title.

    Examples
    --------
    >>> t = np.arange(100) / 100.0
    >>> fig = channels_figure(t, {"x": np.sin(2 * np.pi * 5 * t)}, 100.0, kind="spectrum")
    >>> len(fig.axes)
    1
    """
    if kind not in ("time", "spectrum"):
        raise DataError(f"plot kind must be 'time' or 'spectrum' (got {kind!r})", parameter="kind")
    if fmax is not None and not (math.isfinite(fmax) and fmax > 0):
        raise DataError(f"fmax must be a positive frequency in Hz (got {fmax})", parameter="fmax")
    need = MIN_SAMPLES if kind == "spectrum" else 2
    if time.size < need:
        raise DataError(f"the window holds {time.size} samples; a {kind} plot needs at least {need}")
    names: Sequence[str] = list(channels)
    fig = new_figure(9, 2.2 * len(names) + 0.6)
    axes = fig.subplots(len(names), 1, sharex=True, squeeze=False)
    for ax, name in zip(axes[:, 0], names, strict=True):
        x = channels[name]
        if kind == "time":
            ax.plot(time, x, lw=0.8)
        else:
            f, a = amplitude_spectrum(x, fs)
            ax.semilogy(f, np.maximum(a, 1e-300), lw=0.8)
            if fmax is not None:
                ax.set_xlim(0, fmax)
        ax.set_ylabel(name, fontsize=8)
        ax.grid(True, alpha=0.3)
    axes[-1, 0].set_xlabel("time (s)" if kind == "time" else "frequency (Hz)")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return fig
