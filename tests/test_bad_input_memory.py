"""A record too large to read or to diagnose is refused before the work, with the estimate."""

from __future__ import annotations

import numpy as np
import pytest
from bad_input import refused

from epicycle import ResourceError, load_preset
from epicycle.diagnosis import diagnose
from epicycle.io import Recording
from epicycle.io.files import load_estimate


@pytest.fixture
def folder(tmp_path):
    t = np.arange(20_000) / 10_000.0
    current = 1.0 + 0.01 * np.sin(2 * np.pi * 47.0 * t)
    lines = "".join(f"{a:.6f},{b:.9f}\n" for a, b in zip(t, current, strict=True))
    (tmp_path / "rec.csv").write_text("time,motor_current\n" + lines, "utf-8")
    return tmp_path


def test_a_csv_too_large_to_read_is_refused_before_reading(capsys, folder, monkeypatch):
    # 20 000 rows × 2 columns at 16 B a value: 0.64 MB against a 0.1 MB ceiling
    import epicycle.io.records as records

    monkeypatch.setattr(records, "_columns_from_file", lambda *a: pytest.fail("the file was read"))
    monkeypatch.setenv("EPICYCLE_MEMORY_LIMIT_GB", "1e-4")
    line = refused(capsys, folder, ["diagnose", "rec.csv", "--preset", "paper"], "rec.csv")
    assert "about 20,000 rows × 2 columns" in line and "needs about 0.64 MB" in line
    assert "shorter records" in line


def test_the_estimate_reads_a_parquet_files_metadata_and_its_selected_columns(tmp_path):
    import pyarrow as pa
    import pyarrow.parquet as pq

    pq.write_table(pa.table({f"c{i}": np.zeros(300) for i in range(7)}), tmp_path / "r.parquet")
    assert load_estimate(tmp_path / "r.parquet") == (16.0 * 300 * 7, "300 rows × 7 columns")
    assert load_estimate(tmp_path / "r.parquet", {"c1", "c2", "time"})[0] == 16.0 * 300 * 2


def test_a_record_too_large_to_diagnose_is_refused_with_the_span_that_fits(monkeypatch):
    # 20 000 samples × 2 channels at 150 B: 6 MB against a 1 MB ceiling, 3.33 s of the record fits
    monkeypatch.setenv("EPICYCLE_MEMORY_LIMIT_GB", "1e-3")
    ones = np.ones(20_000)
    rec = Recording("big.csv", 1000.0, {"motor_current": ones, "generator_current": ones})
    with pytest.raises(ResourceError) as err:
        diagnose(rec, load_preset("paper"))
    message = str(err.value)
    assert err.value.parameter == "recording"
    assert "big.csv: diagnosing its 20,000 samples × 2 channels needs about 6 MB" in message
    assert "up to about 3.33 s at 1000 Hz" in message


def test_the_estimate_reads_a_mat_files_listing_and_leaves_other_files_to_their_reader(tmp_path):
    import scipy.io

    scipy.io.savemat(tmp_path / "r.mat", {"motor_current": np.zeros(5000), "time": np.zeros(5000)})
    assert load_estimate(tmp_path / "r.mat") == (16.0 * 10_000, "its 10,000 values")
    (tmp_path / "r.xlsx").write_bytes(b"\0" * 1000)  # unsupported: the reader says so, not the check
    (tmp_path / "v73.mat").write_bytes(b"\0" * 1000)  # not a MAT file scipy lists
    assert load_estimate(tmp_path / "r.xlsx")[0] == 0 and load_estimate(tmp_path / "v73.mat")[0] == 0
