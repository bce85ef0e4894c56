"""Bad input to ``sweep run`` and ``fleet diagnose``, under the error contract of tests/bad_input.py.

Every refusal happens before any cluster starts and before anything is written: a malformed
scheduler address, one where no scheduler answers (checked with a short timeout before
``spec.toml`` and ``cases.json`` are written), ``--workers`` out of range, an axis that repeats a
value. The interrupted and killed runs, counted by their rows, are in tests/test_fleet.py (on its
cluster).
"""

from __future__ import annotations

import json
import socket
import time

import pytest
from bad_input import refused

from epicycle.cli.app import main
from epicycle.errors import ConfigError
from epicycle.fleet import RunOptions, SweepSummary, runner, scheduler, status
from epicycle.fleet.store import claim, write_cases, write_row

SPEC = """\
name = "bad-input"
[base]
preset = "paper"
set = {{"solver.initial_state" = "operating_point"}}
[run]
duration = 0.3
fs = 1000.0
start = 0.1
{axes}
[record]
channels = ["generator_current"]
"""
AXIS = '[[axes]]\nfield = "mesh.sun_stiffness"\nvalues = [5e7, 1e8]\n'
MANIFEST = '[defaults]\npreset = "paper"\n[[records]]\nfile = "a.parquet"\n'


@pytest.fixture
def folder(tmp_path):
    """A spec, a manifest, and a finished sweep folder ``prior`` (whose files must stay as they are)."""
    spec = tmp_path / "spec.toml"
    spec.write_text(SPEC.format(axes=AXIS), "utf-8")
    (tmp_path / "fleet.toml").write_text(MANIFEST, "utf-8")
    prior = tmp_path / "prior"
    claim(prior, spec.read_text("utf-8"))
    write_cases(prior, [{"id": "c1", "params": {"mesh.sun_stiffness": 5e7}}])
    write_row(prior, {"case_id": "c1", "status": "ok", "reason": "", "wall_time_s": 0.1})
    return tmp_path


def commands(out: str = "out") -> dict[str, list[str]]:
    return {
        "sweep": ["sweep", "run", "spec.toml", "--out", out],
        "fleet": ["fleet", "diagnose", "fleet.toml", "--out", out],
    }


# ---------------------------------------------------------------------------- the scheduler address
MALFORMED = [
    "not a url",
    "tcp://host:notaport",
    "tcp://host",
    "tcp://:8786",
    "tcp://host:0",
    "tcp://host:70000",
    "tcp://host:-1",
    "http://host:80",
    "tcp://a:b:c",
    "tcp://host:1.5",
    "",
]


@pytest.mark.parametrize("command", ["sweep", "fleet"])
@pytest.mark.parametrize("address", MALFORMED)
def test_a_malformed_scheduler_address_is_refused_before_anything(capsys, folder, command, address):
    line = refused(capsys, folder, [*commands()[command], "--scheduler", address], "--scheduler")
    assert "scheduler address" in line


def test_the_sweep_shortcut_refuses_a_malformed_address(capsys, folder):
    refused(
        capsys, folder, ["sweep", "spec.toml", "--out", "prior", "--scheduler", "not a url"], "--scheduler"
    )


@pytest.fixture
def quick_timeout(monkeypatch):
    monkeypatch.setattr(scheduler, "CONNECT_TIMEOUT_S", 0.3)


@pytest.fixture
def silent_port():
    """A port that accepts connections and never says a word (a hung or foreign service)."""
    with socket.socket() as srv:
        srv.bind(("127.0.0.1", 0))
        srv.listen(8)
        yield f"tcp://127.0.0.1:{srv.getsockname()[1]}"


@pytest.mark.parametrize(("command", "out"), [("sweep", "out"), ("fleet", "out"), ("sweep", "prior")])
def test_an_unreachable_scheduler_is_refused_before_anything_is_written(
    capsys, folder, quick_timeout, command, out
):
    args = [*commands(out)[command], "--scheduler", "tcp://127.0.0.1:1"]  # nothing listens on port 1
    line = refused(capsys, folder, args, "--scheduler")
    assert "no dask scheduler answers at tcp://127.0.0.1:1 within 0.3 s" in line


@pytest.mark.parametrize("command", ["sweep", "fleet"])
def test_a_port_that_stays_silent_is_refused_within_the_timeout(
    capsys, folder, quick_timeout, silent_port, command
):
    # dask's own connect bounds the connection, not the handshake: this hung a client for ever
    t0 = time.perf_counter()
    refused(capsys, folder, [*commands()[command], "--scheduler", silent_port], "--scheduler")
    assert time.perf_counter() - t0 < 5.0


def test_tls_without_certificates_is_refused_with_the_reason(capsys, folder, quick_timeout):
    line = refused(capsys, folder, [*commands()["sweep"], "--scheduler", "tls://127.0.0.1:1"], "--scheduler")
    assert "TLS" in line


def test_run_options_check_the_address_and_the_workers():
    assert RunOptions(scheduler="tcp://10.1.2.3:8786").scheduler == "tcp://10.1.2.3:8786"
    most = scheduler.max_workers()
    assert RunOptions(scheduler="10.1.2.3:8786", workers=most).workers == most
    for kw in ({"scheduler": 8786}, {"scheduler": " tcp://h:1"}, {"workers": True}, {"workers": most + 1}):
        with pytest.raises(ConfigError) as info:
            RunOptions(**kw)
        assert info.value.parameter == next(iter(kw))


# ---------------------------------------------------------------------------- --workers
@pytest.mark.parametrize("command", ["sweep", "fleet"])
@pytest.mark.parametrize("workers", ["0", "-1", "-100", "1000000", "abc", "2.5", ""])
def test_workers_out_of_range_are_refused(capsys, folder, command, workers):
    # `fleet diagnose --workers 0` hung: an embedded cluster without workers never runs a task
    refused(capsys, folder, [*commands()[command], "--workers", workers], "--workers")


# ---------------------------------------------------------------------------- axes that repeat a case
REPEATS = {
    "a value twice": "values = [5e7, 5e7, 1e8]",
    "an int equal to a float": "values = [100000000, 1e8]",
    "nan twice": "values = [nan, nan]",
    "a grid with start = stop": "grid = {start = 1e8, stop = 1e8, num = 3}",
    "a log grid with start = stop": "grid = {start = 1e8, stop = 1e8, num = 2, log = true}",
    "a grid finer than floats": "grid = {start = 1.0, stop = 1.0000000000000002, num = 5}",
}


@pytest.mark.parametrize("values", REPEATS.values(), ids=REPEATS.keys())
def test_an_axis_repeating_a_value_is_refused(capsys, folder, values):
    # [5e7, 5e7, 1e8] ran 3 cases, then status said 2 ok / 1 remaining for ever and collect gave 2
    (folder / "spec.toml").write_text(SPEC.format(axes=f'[[axes]]\nfield = "mesh.sun_stiffness"\n{values}\n'))
    line = refused(capsys, folder, commands()["sweep"], "mesh.sun_stiffness")
    assert "twice" in line or "duplicate" in line


@pytest.mark.parametrize(
    "second",
    ["values = [3e8]", 'random = {distribution = "uniform", low = 1e8, high = 2e8}'],
    ids=["list", "random"],
)
def test_a_field_swept_by_two_axes_is_refused(capsys, folder, second):
    axes = AXIS + f'[[axes]]\nfield = "mesh.sun_stiffness"\n{second}\n'
    (folder / "spec.toml").write_text(SPEC.format(axes=axes))
    assert "two axes" in refused(capsys, folder, commands("prior")["sweep"], "mesh.sun_stiffness")


# ---------------------------------------------------------------------------- interrupted runs
def test_ctrl_c_while_the_embedded_cluster_starts_exits_130(capsys, tmp_path, monkeypatch):
    def interrupted(workers):
        raise KeyboardInterrupt

    monkeypatch.setattr(runner, "local_cluster", interrupted)
    spec = tmp_path / "spec.toml"
    spec.write_text(SPEC.format(axes=AXIS))
    assert main(["sweep", "run", str(spec), "--out", str(tmp_path / "out"), "--json"]) == 130
    captured = capsys.readouterr()
    summary = SweepSummary.from_dict(json.loads(captured.out))
    assert summary.interrupted and (summary.done, summary.remaining) == (0, 2)
    errors = [line for line in captured.err.splitlines() if line.startswith("error:")]
    assert errors == ["error: interrupted: 2 of 2 cases remain; re-run the same command to finish them"]
    assert status(tmp_path / "out") == {"total": 2, "ok": 0, "failed": 0, "remaining": 2}
