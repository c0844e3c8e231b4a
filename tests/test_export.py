"""``mmtele export``: a run's time series as CSV and as a MATLAB file, each read back equal to
what the Parquet holds to the bit (NaN included; a float32 column as the double it widens to),
and bad requests refused in one line before anything is written."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from mmtele.analysis.export import export
from mmtele.analysis.source import ParquetSource
from mmtele.analysis.timeseries import TimeseriesWriter
from mmtele.errors import LogFileError
from mmtele.record import COLUMNS, UNITS


@pytest.fixture()
def run(tmp_path: Path) -> tuple[Path, np.ndarray]:
    rng = np.random.default_rng(7)
    data = rng.normal(size=(300, len(COLUMNS))) * 10.0 ** rng.integers(-6, 6, len(COLUMNS))
    data[:, 0] = np.arange(300) * 1e-3
    data[5:40, COLUMNS.index("K_true")] = np.nan  # a column with gaps
    w = TimeseriesWriter(tmp_path / "timeseries.parquet", tuple(COLUMNS))
    w.append(data)
    w.close()
    # what the file holds: most columns are stored as float32, read back as doubles
    return tmp_path, ParquetSource(tmp_path / "timeseries.parquet").load(tuple(COLUMNS))


def test_csv_reads_back_to_the_bit(run: tuple[Path, np.ndarray]) -> None:
    import pyarrow.csv as pc

    folder, data = run
    out = export(folder, "csv")
    assert out == folder / "timeseries.csv"
    lines = out.read_text().splitlines()
    assert lines[0].split(",") == list(COLUMNS)
    assert lines[1].split(",")[COLUMNS.index("K_hat")] == UNITS["K_hat"]
    table = pc.read_csv(out, read_options=pc.ReadOptions(skip_rows_after_names=1))
    got = np.column_stack([table[c].to_numpy(zero_copy_only=False).astype(float)
                           for c in COLUMNS])
    assert np.array_equal(got, data, equal_nan=True)


def test_mat_reads_back_to_the_bit_with_its_units(run: tuple[Path, np.ndarray]) -> None:
    from scipy.io import loadmat

    folder, data = run
    out = export(folder, "mat", columns=["K_hat", "F1_meas"])
    m = loadmat(out)
    assert np.array_equal(m["t"].ravel(), data[:, 0])
    assert np.array_equal(m["K_hat"].ravel(), data[:, COLUMNS.index("K_hat")])
    assert "p_ee_x_true" not in m  # only the columns asked for, and t
    assert str(m["units"]["F1_meas"][0, 0][0]) == "N"


def test_a_window_of_some_columns_as_parquet_keeps_their_types_and_units(
        run: tuple[Path, np.ndarray]) -> None:
    import pyarrow.parquet as pq

    folder, data = run
    out = export(folder, "parquet", columns=["F1_meas"], start=0.1, end=0.2)
    table = pq.read_table(out)
    assert table.column_names == ["t", "F1_meas"]
    t = data[:, 0]
    keep = (t >= 0.1) & (t < 0.2)
    assert np.array_equal(table["t"].to_numpy(), t[keep])
    assert np.array_equal(table["F1_meas"].to_numpy().astype(float),
                          data[keep, COLUMNS.index("F1_meas")])
    assert table.schema.field("F1_meas").metadata[b"unit"] == b"N"
    src = pq.read_schema(folder / "timeseries.parquet").field("F1_meas").type
    assert table.schema.field("F1_meas").type == src


def test_bad_requests_are_refused_in_one_line_and_write_nothing(
        run: tuple[Path, np.ndarray]) -> None:
    folder, _ = run
    with pytest.raises(LogFileError, match="not before"):
        export(folder, "csv", start=0.2, end=0.1)
    with pytest.raises(LogFileError, match="no tick"):
        export(folder, "csv", start=5.0)
    with pytest.raises(LogFileError, match="no column K_hatt"):
        export(folder, "csv", columns=["K_hatt"])
    assert not (folder / "timeseries.csv").exists()
    export(folder, "csv")
    with pytest.raises(LogFileError, match="exists"):
        export(folder, "csv")
    export(folder, "csv", force=True)
    (folder / "damaged.parquet").write_bytes(b"PAR1 not really")
    with pytest.raises(LogFileError, match="damaged"):
        export(folder / "damaged.parquet", "mat")
    assert not list(folder.glob("*.part"))
    r = subprocess.run([sys.executable, "-m", "mmtele.cli", "export", str(folder), "--columns",
                        "nope"], capture_output=True, text=True, timeout=60)
    assert r.returncode != 0 and "Traceback" not in r.stderr
    assert len([ln for ln in r.stderr.splitlines() if ln.strip()]) == 1, r.stderr
