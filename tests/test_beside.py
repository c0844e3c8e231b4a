"""The estimators beside (``estimation.beside``): a second set over the run's own samples is what
that set computes when it runs in front, to the bit, and the report sets the two side by side."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq

from mmtele.cli import main

SHORT = str(Path(__file__).resolve().parent / "data" / "short.yaml")
COMPARED = ["K_hat", "B_hat", "n_hat", "F1_hat", "m_x_hat", "m_z_hat", "f_wrist_x_hat",
            "F1_filt", "flex_flags_hat"]


def test_the_set_beside_equals_the_same_set_in_front(tmp_path: Path) -> None:
    both, front = tmp_path / "both", tmp_path / "front"
    assert main(["run", SHORT, "--out", str(both), "--no-progress"]) == 0
    assert main(["run", SHORT, "--out", str(front), "--no-progress", "--no-report",
                 "--set", "estimation.flexible={method: thesis}",
                 "--set", "estimation.inertial={method: thesis, m0: 305 g}",
                 "--set", "estimation.beside=null"]) == 0
    beside = pq.read_table(both / "beside.parquet", columns=COMPARED)
    alone = pq.read_table(front / "timeseries.parquet", columns=COMPARED)
    for name in COMPARED:
        a = beside.column(name).to_numpy()
        b = alone.column(name).to_numpy()
        assert np.array_equal(a, b, equal_nan=True), name
    robust = pq.read_table(both / "timeseries.parquet", columns=["n_hat"]).column(0).to_numpy()
    assert not np.array_equal(robust, beside.column("n_hat").to_numpy(), equal_nan=True)

    m_both = json.loads((both / "metrics.json").read_text())
    m_front = json.loads((front / "metrics.json").read_text())
    assert m_both["estimators"] == {"flexible": "gauss_newton", "inertial": "mass_bias"}
    assert m_both["beside"]["estimators"] == m_front["estimators"] == {
        "flexible": "thesis", "inertial": "thesis"}
    assert m_both["beside"]["flexible"]["n_final"] == m_front["flexible"]["n_final"]
    assert m_both["beside"]["headline"] == m_front["headline"]
    assert "beside" not in m_front

    page = (both / "report.html").read_text()
    assert "The thesis's estimators beside mmtele's, on the same samples" in page
    assert 'src="beside.png"' in page and (both / "beside.png").stat().st_size > 10_000
    manifest = json.loads((both / "manifest.json").read_text())
    assert {"beside.parquet", "beside.png"} <= set(manifest["files"])


def test_the_file_beside_holds_only_what_its_set_computed(tmp_path: Path) -> None:
    """The samples the set beside was fed and the truth are the run's: not written twice, and
    read back through the run's own time series, to the bit."""
    from mmtele.analysis.source import OverlaySource, ParquetSource
    from mmtele.replay.beside import BORROWED

    out = tmp_path / "b"
    assert main(["run", SHORT, "--out", str(out), "--no-progress", "--no-report"]) == 0
    own = ParquetSource(out / "beside.parquet")
    run = ParquetSource(out / "timeseries.parquet")
    assert not set(BORROWED) & set(own.columns)
    assert {"F1_meas", "s_true", "K_hat"} <= set(BORROWED) | set(own.columns)
    both = OverlaySource(own, run, BORROWED)
    names = ["K_hat", "F1_meas", "p_ee_z_meas", "s_true", "t"]
    got = both.load(names, 1234, 5678)
    assert np.array_equal(got[:, 0], own.load(["K_hat"], 1234, 5678)[:, 0], equal_nan=True)
    assert np.array_equal(got[:, 1:4], run.load(names[1:4], 1234, 5678), equal_nan=True)
    assert np.array_equal(got[:, 4], run.load(["t"], 1234, 5678)[:, 0])


def test_what_both_sets_compute_alike_is_written_once(tmp_path: Path) -> None:
    """A column the set beside computes to the bit as the run does (a filter both run alike)
    is left out of its file and read from the run's; one that differs anywhere stays."""
    from mmtele.analysis.source import OverlaySource, ParquetSource
    from mmtele.analysis.timeseries import rewrite_without, same_columns
    from mmtele.record import COLUMNS
    from mmtele.replay.beside import BORROWED

    out = tmp_path / "b"
    assert main(["run", SHORT, "--out", str(out), "--no-progress", "--no-report"]) == 0
    own = ParquetSource(out / "beside.parquet")
    run = ParquetSource(out / "timeseries.parquet")
    left_out = [c for c in COLUMNS if c not in own.columns and c not in BORROWED]
    assert {"a_ee_x_filt", "f_wrist_z_filt", "xdot_filt"} <= set(left_out)  # the same filters
    assert {"K_hat", "F1_filt", "f_wrist_x_hat"} <= set(own.columns)  # their own results
    assert same_columns(out / "beside.parquet", out / "timeseries.parquet",
                        [c for c in own.columns if c != "t"]) == []  # none left to share
    both = OverlaySource(own, run, (*BORROWED, *left_out))
    got = both.load(["a_ee_x_filt", "K_hat"], 0, 3000)
    assert np.array_equal(got[:, 0], run.load(["a_ee_x_filt"], 0, 3000)[:, 0], equal_nan=True)
    # a column that differs in one value is kept
    spare = tmp_path / "spare.parquet"
    spare.write_bytes((out / "timeseries.parquet").read_bytes())
    assert same_columns(spare, out / "timeseries.parquet", ["K_hat", "t"]) == ["K_hat", "t"]
    rewrite_without(spare, ["K_hat"])
    assert "K_hat" not in ParquetSource(spare).columns
    assert np.array_equal(ParquetSource(spare).load(["t", "F1_meas"]),
                          run.load(["t", "F1_meas"]), equal_nan=True)
    import pyarrow as pa

    table = pq.read_table(out / "timeseries.parquet")
    k = table.column("K_hat").to_numpy().copy()
    k[-1] = np.nextafter(k[-1], np.float32(np.inf))  # one value, one bit
    table = table.set_column(table.schema.get_field_index("K_hat"), "K_hat",
                             pa.array(k, pa.float32()))
    pq.write_table(table, spare, row_group_size=30000)
    assert same_columns(spare, out / "timeseries.parquet", ["K_hat", "t"]) == ["t"]


def test_a_summary_record_keeps_neither_time_series(tmp_path: Path) -> None:
    out = tmp_path / "s"
    assert main(["run", SHORT, "--out", str(out), "--no-progress", "--no-report",
                 "--record", "summary"]) == 0
    assert not (out / "timeseries.parquet").exists() and not (out / "beside.parquet").exists()
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["beside"]["estimators"]["flexible"] == "thesis"
