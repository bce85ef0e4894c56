"""Matplotlib figures of simulation channels (time traces and amplitude spectra)."""

from __future__ import annotations

from pathlib import Path

import numpy as np


def plot_channels(
    result,
    channels: list[str],
    kind: str = "time",
    start: float | None = None,
    stop: float | None = None,
    fmax: float | None = None,
    path: str | Path | None = None,
):
    """Draw channels of a result, one axis per channel, and optionally save the figure (PNG).

    Parameters
    ----------
    result : SimulationResult
    channels : list of str
        Channel names.
    kind : {"time", "spectrum"}
        Time traces, or amplitude spectra (:func:`amplitude_spectrum`) of the window.
    start, stop : float, optional
        Time window, s.
    fmax : float, optional
        Upper frequency limit of spectra, Hz.
    path : str or Path, optional
        Save the figure there (written atomically).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .errors import DataError
    from .signal import amplitude_spectrum

    if kind not in ("time", "spectrum"):
        raise DataError(f"plot kind must be 'time' or 'spectrum' (got {kind!r})")
    mask = result.window(start, stop)
    if mask.sum() < 2:
        raise DataError(f"the window [{start}, {stop}) s holds fewer than 2 samples")
    fig, axes = plt.subplots(
        len(channels), 1, figsize=(9, 2.2 * len(channels) + 0.6), sharex=True, squeeze=False
    )
    t = result.time[mask]
    for ax, name in zip(axes[:, 0], channels, strict=True):
        x = result[name][mask]
        if kind == "time":
            ax.plot(t, x, lw=0.8)
        else:
            f, a = amplitude_spectrum(x, result.fs)
            ax.semilogy(f, np.maximum(a, 1e-300), lw=0.8)
            if fmax:
                ax.set_xlim(0, fmax)
        ax.set_ylabel(name, fontsize=8)
        ax.grid(True, alpha=0.3)
    axes[-1, 0].set_xlabel("time (s)" if kind == "time" else "frequency (Hz)")
    title = result.config.name or "simulation"
    if result.config.model.paper_literal:
        title += " — paper_literal (not physically consistent)"
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    if path is not None:
        from .io import atomic_write

        atomic_write(path, lambda tmp: fig.savefig(tmp, dpi=120, format="png"))
    return fig
