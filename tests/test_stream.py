"""A run streamed to a file (epicycle.dynamics.stream) is the run held in memory, bit for bit, and
streams in bounded memory: two integration segments and one row group at a time.

The memory is checked through the writer's chunking (row groups of a fixed size, whatever the
duration; the integration hands the sink at most two segments at once), not by timing or by
measuring the process: the figure for one hour at 10 kHz is in the README.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from epicycle import SimulationResult, load_preset, simulate
from epicycle.cli.app import main
from epicycle.dynamics import stream
from epicycle.dynamics.integration import MemorySink, integrate
from epicycle.dynamics.kernel import n_outputs
from epicycle.dynamics.simulation import prepare
from epicycle.dynamics.stream import simulate_to_file
from epicycle.errors import DataError
from epicycle.io import read_table_with_metadata

# short segments and small row groups: a short run crosses many of both
OVERRIDES = {"solver.chunk": 0.02, "solver.initial_state": "operating_point"}
DURATION, FS = 0.6, 4000.0


@pytest.fixture(scope="module")
def cfg():
    return load_preset("paper", OVERRIDES)


@pytest.fixture(scope="module")
def in_memory(cfg):
    return simulate(cfg, DURATION, FS)


@pytest.fixture
def small_groups(monkeypatch):
    monkeypatch.setattr(stream, "STREAM_ROW_GROUP_BYTES", 60_000)  # ≈ 2 segments of 80 rows


def _bits(x: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(x, dtype=np.float64).view(np.int64)


def _metadata(path) -> dict:
    meta = json.loads(read_table_with_metadata(path)[1])
    for key in ("wall_time_s", "load_time_s"):
        meta["solver"].pop(key)
    return meta


@pytest.mark.parametrize("suffix", [".parquet", ".csv"])
def test_the_streamed_file_is_the_run_in_memory_bit_for_bit(cfg, in_memory, small_groups, tmp_path, suffix):
    run = simulate_to_file(cfg, DURATION, FS, tmp_path / f"run{suffix}", start=0.25)
    assert run.row_groups > 5  # several row groups, each of several segments
    back = SimulationResult.load(run.path)
    assert list(back.channels) == list(in_memory.channels)
    assert np.array_equal(_bits(back.time), _bits(in_memory.time))
    for name, values in in_memory.channels.items():  # vibration too: the record's mean force
        assert np.array_equal(_bits(back[name]), _bits(values)), name
    assert back.energy == in_memory.energy == run.energy
    assert np.array_equal(_bits(back.final_state), _bits(in_memory.final_state))
    assert np.array_equal(_bits(run.final_state), _bits(in_memory.final_state))
    saved = in_memory.save(tmp_path / f"saved{suffix}")
    assert _metadata(run.path) == _metadata(saved)  # the metadata line, wall times aside
    expected = in_memory.summary(start=0.25)
    got = dict(run.summary)
    for summary in (expected, got):
        for key in ("wall_time_s", "load_time_s"):
            summary["solver"].pop(key)
    assert got == expected  # the summary's statistics identical, not merely close


def test_the_chunking_does_not_grow_with_the_duration(cfg, small_groups, tmp_path):
    import pyarrow.parquet as pq

    short = simulate_to_file(cfg, 0.3, FS, tmp_path / "short.parquet")
    long = simulate_to_file(cfg, 0.6, FS, tmp_path / "long.parquet")
    assert short.rows_per_group == long.rows_per_group
    assert long.rows_per_group % prepare(cfg, 0.3, FS).per_segment == 0  # whole segments
    assert long.row_groups == 2 * short.row_groups
    for run in (short, long):
        meta = pq.ParquetFile(run.path).metadata
        assert meta.num_row_groups == run.row_groups
        sizes = [meta.row_group(i).num_rows for i in range(meta.num_row_groups)]
        assert max(sizes) <= run.rows_per_group and sum(sizes) == run.samples


def test_the_integration_holds_at_most_two_segments(cfg):
    """A sink is told each segment is finished before it is asked for the buffers two segments on,
    so that two buffers suffice (the streamed sink has two)."""
    run = prepare(cfg, DURATION, FS)
    memory = MemorySink(run.n_samples, run.model.n_state, n_outputs(run.model.params))
    events = []

    class Recording:
        def buffers(self, i0, i1):
            events.append(("buffers", i0))
            return memory.buffers(i0, i1)

        def finished(self, i0, i1, states, outputs):
            events.append(("finished", i0))

    integrate(run, Recording())
    starts = [i0 for kind, i0 in events if kind == "buffers"]
    assert len(starts) > 10
    for k, i0 in enumerate(starts[2:], start=2):
        asked = events.index(("buffers", i0))
        assert ("finished", starts[k - 2]) in events[:asked]
    assert [i0 for kind, i0 in events if kind == "finished"] == starts  # in order, each once


def test_the_streamed_memory_estimate_is_bounded():
    from epicycle.config.limits import STREAM_ROW_GROUP_BYTES
    from epicycle.dynamics.simulation import memory_estimate

    cfg = load_preset("paper")
    hour = memory_estimate(cfg, 36_000_000, 10_000.0, ".parquet")
    assert hour == memory_estimate(cfg, 360_000_000, 10_000.0, ".parquet")
    assert hour < 10 * STREAM_ROW_GROUP_BYTES < 1e9


def test_an_interrupted_stream_leaves_nothing(cfg, small_groups, tmp_path):
    (tmp_path / "run.parquet").write_bytes(b"an older run")

    def interrupt(fraction, wall):
        if fraction > 0.95:  # while the row groups are written
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        simulate_to_file(cfg, DURATION, FS, tmp_path / "run.parquet", progress=interrupt)
    assert [p.name for p in tmp_path.iterdir()] == ["run.parquet"]
    assert (tmp_path / "run.parquet").read_bytes() == b"an older run"


@pytest.mark.parametrize(
    ("name", "start", "parameter"), [("run.json", None, "path"), ("run.parquet", 5.0, "start")]
)
def test_stream_refusals(cfg, tmp_path, name, start, parameter):
    with pytest.raises(DataError) as err:
        simulate_to_file(cfg, DURATION, FS, tmp_path / name, start=start)
    assert err.value.parameter == parameter
    assert list(tmp_path.iterdir()) == []


def test_simulate_out_streams_and_the_file_loads_like_any_other(capsys, tmp_path, monkeypatch):
    from epicycle.config import limits

    monkeypatch.setattr(limits, "STREAM_ABOVE_SAMPLES", 100)  # this run of 800 samples streams
    monkeypatch.chdir(tmp_path)
    args = ["simulate", "-p", "paper", "--duration", "0.4", "--fs", "2000", "--out", "run.parquet"]
    assert main([*args, "--set", "solver.chunk=0.05", "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["output"] == "run.parquet" and summary["solver"]["samples"] == 800
    res = SimulationResult.load("run.parquet")
    assert res.summary()["channels"] == summary["channels"]
    assert main(["plot", "run.parquet", "--out", "p.png", "--channels", "vibration,sun_speed"]) == 0
    assert (tmp_path / "p.png").stat().st_size > 0


def test_a_failed_integration_leaves_no_file(capsys, tmp_path):
    """Exit 1, one line, and neither the file nor its spill on disk."""
    from bad_input import refused

    args = ["simulate", "-p", "paper", "--duration", "0.5", "--out", "run.parquet"]
    stiff = ["--set", "generator.inductance=1e-13", "--set", "solver.max_steps_per_chunk=2000"]
    refused(capsys, tmp_path, [*args, *stiff], "integration failed", code=1)
