"""A simulation streamed to a Parquet or CSV file in bounded memory.

:func:`simulate_to_file` writes the file :func:`~epicycle.dynamics.simulation.simulate` followed by
:meth:`~epicycle.dynamics.result.SimulationResult.save` would write — the same columns, bit for
bit, and the same metadata (configuration, version, solver statistics, energy ledger, final
state), so that :meth:`SimulationResult.load`, ``epicycle plot`` and ``epicycle diagnose`` read it
like any other — while holding only a few segments of the run at a time, in two passes:

1. the integration: each finished segment's states and kernel outputs go to an anonymous spill
   file in the output's folder (it has no name, so it vanishes with the process whatever
   happens), and the sums of each planet's ring-mesh force are accumulated (:class:`BlockSum`);
2. the channels: the spill is read back one row group at a time (whole segments,
   :data:`~epicycle.config.limits.STREAM_ROW_GROUP_BYTES` of channels), each row group's channels
   are assembled exactly as :func:`simulate` assembles the whole run's
   (:func:`~epicycle.dynamics.simulation.assemble_channels`), its statistics added to the summary
   and the row group written to a temporary file, renamed into place at the end.

Two passes because every channel of a sample is a function of that sample's state and outputs
alone *except* the ring transducer's ``vibration``, which subtracts each planet's mean ring-mesh
force over the whole record (a fixed transducer does not see static load; the transmission window
itself depends only on the sample's own carrier and ring angles, so no neighbouring samples are
needed across segment boundaries). The mean is known once the integration has finished.
"""

from __future__ import annotations

import shutil
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from epicycle.config import Config
from epicycle.config.limits import STREAM_ROW_GROUP_BYTES, gigabytes
from epicycle.dynamics.integration import Run, integrate
from epicycle.dynamics.kernel import n_outputs
from epicycle.dynamics.layout import LEDGER
from epicycle.dynamics.ledger import EnergyLedger
from epicycle.dynamics.result import BlockSum, ChannelStats, result_metadata, summary_data
from epicycle.dynamics.simulation import (
    assemble_channels,
    column_count,
    prepare,
    ring_force_rows,
    stored_energy_row,
)
from epicycle.errors import DataError, ResourceError, SolverError
from epicycle.io import TABLE_SUFFIXES, ModelInputs, TableStream, atomic_write, check_writable
from epicycle.results import dumps
from epicycle.version import __version__

_CSV_BYTES_PER_VALUE = 25  # "%.17g" and a separator


@dataclass(frozen=True)
class StreamedRun:
    """What :func:`simulate_to_file` reports: the file, the summary of the window it was asked
    for (:meth:`SimulationResult.summary`'s, identical), the energy ledger, the solver statistics,
    the final state, and how the file was written (row groups of at most ``rows_per_group``)."""

    path: Path
    config: Config
    summary: dict
    energy: EnergyLedger
    solver: dict
    final_state: np.ndarray
    samples: int
    row_groups: int
    rows_per_group: int


class _Spill:
    """The integration's sink: two alternating segment buffers; each finished segment appended to
    an anonymous file, its ring-mesh forces summed, the first and last sample's energies kept."""

    def __init__(self, run: Run, folder: Path) -> None:
        model = run.model
        per, self.n_state, self.n_out = run.per_segment, model.n_state, n_outputs(model.params)
        self._buffers = [(np.empty((per + 1, self.n_state)), np.empty((self.n_out, per))) for _ in range(2)]
        self._next = 0
        self.file = tempfile.TemporaryFile(dir=folder, prefix=".epicycle-", suffix=".spill")
        self.sizes: list[int] = []
        self.ring_rows, self.stored_row = ring_force_rows(model), stored_energy_row(model)
        self.ring_sums = [BlockSum() for _ in self.ring_rows]
        self.stored0 = 0.0
        self.ledger_last = np.zeros(len(LEDGER))
        self.stored_last = 0.0
        self.ledger = model.state.ledger
        self.hss_energy = model.state.hss_damping_energy  # a compliant high-speed shaft's (else None)
        self.hss_twist = model.state.hss_twist
        self.hss_spring = 0.5 * model.turbine.hss_stiffness if model.hss_on else 0.0
        self.hss_last, self.twist0, self.twist_last = 0.0, 0.0, 0.0

    def buffers(self, i0: int, i1: int) -> tuple[np.ndarray, np.ndarray]:
        states, outputs = self._buffers[self._next]
        self._next ^= 1
        return states[: i1 - i0 + 1], outputs[:, : i1 - i0]

    def finished(self, i0: int, i1: int, states: np.ndarray, outputs: np.ndarray) -> None:
        if not np.all(np.isfinite(outputs)):
            raise SolverError("the solution diverged: non-finite mesh forces")
        for total, row in zip(self.ring_sums, self.ring_rows, strict=True):
            total.add(outputs[row])
        if i0 == 0:
            self.stored0 = float(outputs[self.stored_row, 0])
        self.ledger_last = states[-2, self.ledger].copy()
        if self.hss_energy is not None:
            self.hss_last = float(states[-2, self.hss_energy])
            self.twist_last = float(states[-2, self.hss_twist])
            if i0 == 0:
                self.twist0 = float(states[0, self.hss_twist])
        self.stored_last = float(outputs[self.stored_row, -1])
        np.ascontiguousarray(states[:-1]).tofile(self.file)
        np.ascontiguousarray(outputs).tofile(self.file)
        self.sizes.append(i1 - i0)

    def energy(self) -> EnergyLedger:
        """The ledger at the last sample (:meth:`EnergyLedger.from_channels` of the whole run)."""
        values = {name: float(v) for name, v in zip(LEDGER, self.ledger_last, strict=True)}
        if self.hss_energy is not None:
            values["hss_damping_loss"] = self.hss_last
            spring = self.hss_spring * self.twist_last**2 - self.hss_spring * self.twist0**2
            values["hss_spring_energy_change"] = spring
        return EnergyLedger(**values, stored_energy_change=float(self.stored_last - self.stored0))

    def segments(self):
        """The spilled segments again, in order: (states, outputs) of each."""
        self.file.seek(0)
        for m in self.sizes:
            states = np.fromfile(self.file, count=m * self.n_state).reshape(m, self.n_state)
            yield states, np.fromfile(self.file, count=self.n_out * m).reshape(self.n_out, m)


def _check_disk(path: Path, run: Run) -> None:
    """Refuse a run whose file and spill would not fit on the output's file system."""
    n, model = run.n_samples, run.model
    per_value = 8 if path.suffix.lower() == ".parquet" else _CSV_BYTES_PER_VALUE
    needed = n * 8 * (model.n_state + n_outputs(model.params)) + n * column_count(run.config) * per_value
    free = shutil.disk_usage(path.parent if str(path.parent) else ".").free
    if needed > free:
        raise ResourceError(
            f"{path}: the run needs about {gigabytes(needed)} of disk while it is written (the file "
            f"and the integration's spill), and {gigabytes(free)} are free: shorten the run, lower "
            "fs, or write it elsewhere"
        )


def _group_rows(run: Run, n_columns: int) -> int:
    """Rows of a row group: whole segments, about STREAM_ROW_GROUP_BYTES of channels."""
    per = run.per_segment
    return per * max(1, STREAM_ROW_GROUP_BYTES // (8 * n_columns * per))


def simulate_to_file(
    config: Config,
    duration: float,
    fs: float,
    path: str | Path,
    *,
    start: float | None = None,
    progress: Callable[[float, float], None] | None = None,
    initial_state: np.ndarray | None = None,
    inputs: ModelInputs | None = None,
) -> StreamedRun:
    """Simulate like :func:`~epicycle.dynamics.simulation.simulate` and write every channel to
    ``path`` (``.parquet`` or ``.csv``) in bounded memory (see the module text).

    Parameters
    ----------
    config, duration, fs, initial_state, inputs
        As for :func:`~epicycle.dynamics.simulation.simulate`.
    path : str or Path
        The file to write (atomically: a temporary file renamed into place).
    start : float, optional
        Start of the summary's window, s (default: the first sample).
    progress : callable, optional
        ``progress(fraction_done, wall_seconds)``: the integration is the first 90 %, the
        writing the last 10 %.

    Returns
    -------
    StreamedRun
        The file, the summary of ``[start, duration)``, the energy ledger, the solver statistics
        and the final state; :meth:`SimulationResult.load(path) <SimulationResult.load>` reads
        the channels.

    Raises
    ------
    DataError
        ``path`` cannot be written, or is not a ``.parquet`` or ``.csv`` file; the window holds
        no sample (``parameter="start"``).
    ResourceError
        The file and the spill would not fit on the disk; too many samples.
    SolverError
        The integration failed; no file is left behind.

    Examples
    --------
    >>> import tempfile
    >>> from epicycle import SimulationResult, load_preset
    >>> with tempfile.TemporaryDirectory() as folder:
    ...     run = simulate_to_file(load_preset("paper"), 0.05, 2000, Path(folder) / "run.parquet")
    ...     res = SimulationResult.load(run.path)
    >>> res["sun_speed"].shape, run.row_groups
    ((100,), 1)
    """
    path = Path(path)
    if path.suffix.lower() not in TABLE_SUFFIXES:
        got = path.suffix or "no suffix"
        message = f"{path}: a streamed run is written to .parquet or .csv (got {got!r})"
        raise DataError(message, parameter="path")
    check_writable(path)
    run = prepare(config, duration, fs, initial_state, inputs, output=path.suffix.lower())
    first = run.first_sample(start)
    if first is None:
        last = (run.n_samples - 1) / run.fs
        raise DataError(
            f"the window [{start}, None) s holds no sample of the run (0 to {last:.6g} s)", parameter="start"
        )
    _check_disk(path, run)
    folder = path.parent if str(path.parent) else Path(".")
    spill = _Spill(run, folder)
    try:
        scale = None if progress is None else (lambda f, w: progress(0.9 * f, w))
        final, steps, chunks = integrate(run, spill, scale)
        solver, energy = run.stats(steps, chunks), spill.energy()
        meta = result_metadata(config, __version__, solver, energy, None, final, {})
        stats, groups, rows = _write(path, run, spill, first, dumps(meta, indent=None), progress)
    finally:
        spill.file.close()
    window = (first / run.fs, (run.n_samples - 1) / run.fs)
    summary = summary_data(window, stats, energy, solver, __version__, None, config)
    return StreamedRun(path, config, summary, energy, solver, final.copy(), run.n_samples, groups, rows)


def _write(path: Path, run: Run, spill: _Spill, first: int, metadata: str, progress):
    """Pass 2: the channels row group by row group into ``path`` (atomically); returns the
    channels' statistics from sample ``first`` on, the row groups and their rows."""
    means = np.array([total.total() / total.count for total in spill.ring_sums])
    stats: dict[str, ChannelStats] = {}
    out: dict = {}

    def flush(table: TableStream, states: list, outputs: list, i0: int) -> int:
        y = states[0] if len(states) == 1 else np.concatenate(states)
        k = outputs[0] if len(outputs) == 1 else np.concatenate(outputs, axis=1)
        ch = assemble_channels(run.config, run.model, y, k, means, spill.stored0)
        i1 = i0 + y.shape[0]
        for name, values in ch.items():
            stats.setdefault(name, ChannelStats()).add(values[max(first - i0, 0) :])
        table.write({"time": run.time(i0, i1), **ch})
        states.clear()
        outputs.clear()
        if progress is not None:
            progress(0.9 + 0.1 * i1 / run.n_samples, time.perf_counter() - run.wall0)
        return i1

    def write(tmp: Path) -> None:
        out["rows"] = group = _group_rows(run, column_count(run.config))
        with TableStream(tmp, metadata, path.suffix) as table:
            states, outputs, i0, held = [], [], 0, 0
            for y, k in spill.segments():
                states.append(y)
                outputs.append(k)
                held += y.shape[0]
                if held >= group:
                    i0, held = flush(table, states, outputs, i0), 0
            if states:
                i0 = flush(table, states, outputs, i0)
            out["groups"] = table.pieces

    atomic_write(path, write)
    return stats, out["groups"], out["rows"]
