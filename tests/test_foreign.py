"""A recording from another rig: a Parquet table with its own column names, a text column, the
wrist force as the load on the hand, the finger-force sensor on the -y side, sampled at 500 Hz,
and a grasp from a support before the lift. Replay maps it with ``--column``, brings it into
mmtele's conventions, warns when the conventions chosen contradict the data, and finds the
contact onset (and so ``w0``), the lift-off and the first motion in the data."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from mmtele.bag.table import MEASURED
from mmtele.cli import main

SHORT = str(Path(__file__).resolve().parent / "data" / "short.yaml")
THEIRS = {"t": "time", "F1_meas": "finger_N", "w_meas": "width",
          **{f"{q}_{ax}_meas": f"{q.split('_')[0]}{ax}" for q in ("p_ee", "v_ee", "f_wrist")
             for ax in "xyz"}}
W0, MASS, K, N = 0.060, 0.305, 8e4, 1.5  # the object of the short scenario (paper's)
APPROACH, ON_TABLE, LIFT, RISE = 1.0, 0.3, 0.5, 0.010  # [s], [s], [s], [m]


def _foreign(run: Path, out: Path) -> dict[str, float]:
    """The run's measurements after a grasp from a support, in another rig's conventions."""
    rec = pq.read_table(run / "timeseries.parquet", columns=["t", *MEASURED])
    d = {c: rec.column(c).to_numpy().astype(float) for c in rec.column_names}
    rng = np.random.default_rng(7)
    dt = 1e-3
    n_a, n_h, n_l = int(APPROACH / dt), int(ON_TABLE / dt), int(LIFT / dt)
    n_pre = n_a + n_h + n_l
    pre = {c: np.full(n_pre, d[c][0]) for c in MEASURED}
    w_a = np.linspace(0.066, d["w_meas"][0], n_a)
    pre["w_meas"][:n_a] = w_a
    x = np.maximum(0.0, 0.5 * (W0 - w_a))
    pre["F1_meas"][:n_a] = K * x**N
    for c in ("v_ee_x_meas", "v_ee_y_meas", "v_ee_z_meas", "f_wrist_x_meas", "f_wrist_y_meas"):
        pre[c][:] = 0.0
    # the support bears the object until the lift, whose first 0.2 s hand its weight over
    fz = np.zeros(n_pre)
    ramp = int(0.2 / dt)
    fz[n_a + n_h:n_a + n_h + ramp] = np.linspace(0.0, MASS * 9.81, ramp)
    fz[n_a + n_h + ramp:] = MASS * 9.81
    pre["f_wrist_z_meas"] = fz
    z0 = d["p_ee_z_meas"][0]
    pre["p_ee_z_meas"][:n_a + n_h] = z0 - RISE
    pre["p_ee_z_meas"][n_a + n_h:] = z0 - RISE + np.linspace(0.0, RISE, n_l)
    pre["v_ee_z_meas"][n_a + n_h:] = RISE / LIFT
    for c in ("F1_meas", "f_wrist_x_meas", "f_wrist_y_meas", "f_wrist_z_meas"):
        pre[c] = pre[c] + rng.normal(0.0, 0.02, n_pre)
    cols = {c: np.concatenate([pre[c], d[c]]) for c in MEASURED}
    t = np.arange(cols["F1_meas"].size) * dt
    # the other rig: the load on the hand, the sensor on the -y side, 500 Hz, its own names
    for c in ("f_wrist_x_meas", "f_wrist_y_meas", "f_wrist_z_meas"):
        cols[c] = -cols[c]
    for c in ("p_ee_y_meas", "v_ee_y_meas", "f_wrist_y_meas"):
        cols[c] = -cols[c]
    table = {THEIRS["t"]: t[::2], **{THEIRS[c]: v[::2] for c, v in cols.items()},
             "label": np.where(t[::2] < APPROACH, "approach", "carry").tolist()}
    pq.write_table(pa.table(table), out)
    return {"contact_s": (0.066 - W0) / (0.066 - d["w_meas"][0]) * APPROACH,
            "lift_s": APPROACH + ON_TABLE}


@pytest.fixture(scope="module")
def recording(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict[str, float]]:
    tmp = tmp_path_factory.mktemp("foreign")
    assert main(["run", SHORT, "--out", str(tmp / "run"), "--no-progress", "--no-report",
                 "--set", "estimation.beside={}"]) == 0
    truth = _foreign(tmp / "run", tmp / "theirs.parquet")
    return tmp / "theirs.parquet", truth


def _columns() -> list[str]:
    return [a for ours, theirs in THEIRS.items() for a in ("--column", f"{ours}={theirs}")]


def test_their_conventions_map_onto_ours_and_the_phases_are_found(
        recording: tuple[Path, dict[str, float]], tmp_path: Path,
        capsys: pytest.CaptureFixture[str]) -> None:
    path, truth = recording
    out = tmp_path / "right"
    assert main(["replay", str(path), "--out", str(out), "--no-report", *_columns(),
                 "--wrist-force", "hand", "--finger-side", "minus-y"]) == 0
    captured = capsys.readouterr()
    assert "warning" not in captured.err, captured.err
    m = json.loads((out / "metrics.json").read_text())
    r = m["replay"]
    ph = r["phases"]
    assert not ph["in_contact_at_start"]
    assert abs(ph["contact_s"] - truth["contact_s"]) < 0.02
    assert abs(ph["w0_m"] - W0) < 3e-4  # within 0.3 mm, from the data alone
    assert truth["lift_s"] < ph["liftoff_s"] < truth["lift_s"] + LIFT
    # the flexible estimator starts at the onset, so that it sees the closing ramp; the
    # inertial one at the lift-off, so that it never sees the support's reaction
    assert r["start_s"] == ph["contact_s"] and r["inertial_start_s"] == ph["liftoff_s"]
    series = pq.read_table(out / "timeseries.parquet", columns=["t", "x_filt", "m_x_hat"])
    t_s, x_s, m_s = (series.column(c).to_numpy() for c in ("t", "x_filt", "m_x_hat"))
    before_lift = t_s < ph["liftoff_s"] - ph["contact_s"]
    assert np.nanmin(x_s[before_lift]) < 2e-4 < 2e-3 < np.nanmax(x_s[before_lift])  # the ramp
    assert np.all(m_s[before_lift] == 0.5)  # the mass prior, held until the lift-off
    assert any("ignored the column 'label'" in n for n in r["notes"])
    assert any("onto the 1 ms tick grid" in n for n in r["notes"])
    assert "ignored the column 'label'" in captured.out
    w0_used = pq.read_table(out / "timeseries.parquet", columns=["w0_hat"]).column(0)
    assert np.nanmax(np.abs(w0_used.to_numpy() - ph["w0_m"])) < 1e-6
    # no support phase in what the estimators saw: the masses hold the object's
    assert abs(m["inertial"]["x"]["mass_final_kg"] - MASS) < 0.05 * MASS  # mmtele's, from 0.5 kg
    assert set(m["inertial"]["x"]) >= {"from motion"} and set(m["flexible"]) >= {"in contact"}
    assert m["validation"]["inertial_x"]["stretches"] >= 1
    # a replay counts its estimators' resets as a simulated run does
    assert isinstance(m["counters"]["flexible_resets"], int)
    assert isinstance(m["counters"]["inertial_resets"], int)


def test_conventions_the_data_contradict_are_named(
        recording: tuple[Path, dict[str, float]], tmp_path: Path,
        capsys: pytest.CaptureFixture[str]) -> None:
    path, _ = recording
    assert main(["replay", str(path), "--out", str(tmp_path / "wrong"), "--no-report",
                 *_columns()]) == 0
    err = capsys.readouterr().err
    assert "--wrist-force hand" in err and "--finger-side minus-y" in err
    assert "Traceback" not in err
    # the finger on the wrong side: the shift compensation adds the shift instead of removing it
    assert main(["replay", str(path), "--out", str(tmp_path / "side"), "--no-report",
                 *_columns(), "--wrist-force", "hand"]) == 0
    assert main(["replay", str(path), "--out", str(tmp_path / "right"), "--no-report",
                 *_columns(), "--wrist-force", "hand", "--finger-side", "minus-y"]) == 0

    def followed(run: str) -> float:
        m = json.loads((tmp_path / run / "metrics.json").read_text())
        return m["flexible"]["in contact"]["variation_explained_vs_raw_pct"]  # mmtele's, in front

    assert followed("right") > followed("side") + 5.0


def test_a_missing_column_names_the_option(recording: tuple[Path, dict[str, float]],
                                           tmp_path: Path,
                                           capsys: pytest.CaptureFixture[str]) -> None:
    path, _ = recording
    assert main(["replay", str(path), "--out", str(tmp_path / "x"), "--no-report"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--column OURS=THEIRS" in err[0] and "finger_N" in err[0]
