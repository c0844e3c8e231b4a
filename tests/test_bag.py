"""ROS 2 bags of runs: the encoder against rosbags, a bag both readers open, a bag cut short by a
kill, replay that reproduces the run's estimates to the bit, a user's bag through a topic map,
and every bad input a named error."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("rosbags")

from mmtele.bag.messages import TOPICS, BagError, Layout, _example, typestore  # noqa: E402
from mmtele.bag.reader import parse_topic_map  # noqa: E402
from mmtele.cli import main  # noqa: E402
from mmtele.runs import execute, replay_into  # noqa: E402
from mmtele.scenario import load_scenario  # noqa: E402

SHORT = ["duration=8", "estimation.flexible.method=gauss_newton",
         "estimation.inertial.method=mass_bias",
         "operator.motion=[{start: 1, duration: 6, frequency: 0.5, amplitude: [0.05, 0.05]}]",
         "operator.grip=[{start: 1, duration: 6, frequency: 0.25, amplitude: 0.003}]",
         "analysis.inertial_windows={}", "analysis.flexible_windows={}"]
ESTIMATES = ("K_hat", "B_hat", "n_hat", "m_x_hat", "m_z_hat", "F1_hat", "f_wrist_x_hat",
             "F1_filt", "a_ee_y_filt")


def _read_all(bag: Path) -> dict[str, list[int]]:
    return {topic: [stamp for stamp, _ in msgs] for topic, msgs in _messages(bag).items()}


def _messages(bag: Path) -> dict[str, list[tuple[int, bytes]]]:
    from rosbags.highlevel import AnyReader

    out: dict[str, list[tuple[int, bytes]]] = {}
    with AnyReader([bag]) as reader:
        for conn, stamp, raw in reader.messages():
            out.setdefault(conn.topic, []).append((stamp, bytes(raw)))
    return out


@pytest.fixture(scope="module")
def run_with_bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("run")
    execute(load_scenario("paper-squeeze", SHORT), out, report=False, bag=True)
    return out


def test_the_encoder_writes_what_rosbags_writes() -> None:
    ts = typestore()
    rng = np.random.default_rng(4)
    for topic in TOPICS:
        layout = Layout(ts, topic)
        n = 6
        stamps = rng.integers(0, 10**13, n)
        values = [rng.normal(size=n) if c else None for c in topic.columns]
        if not layout.stamped:  # integers, and NaN for none
            values = [np.array([0.0, 7.0, 2.0**40, np.nan, 3.0, 1.0])]
        enc = layout.encode(stamps, values)
        for i in range(n):
            vals = [v[i] if v is not None else d
                    for v, d in zip(values, layout.defaults, strict=True)]
            if not layout.stamped:
                vals = [int(vals[0]) if np.isfinite(vals[0]) else -1]
            ref = ts.serialize_cdr(_example(ts, topic, vals, int(stamps[i] // 10**9),
                                            int(stamps[i] % 10**9)), topic.msgtype)
            assert enc[i].tobytes() == bytes(ref), topic.name
        decoded = layout.decode([enc[i].tobytes() for i in range(n)])
        assert decoded is not None
        if layout.stamped:
            assert np.array_equal(decoded[0], stamps)


def test_a_runs_bag_opens_with_rosbags_and_with_the_mcap_reader(run_with_bag: Path) -> None:
    from mcap.reader import make_reader

    from mmtele.analysis.timeseries import read_timeseries

    bag = run_with_bag / "bag"
    run, cols = read_timeseries(run_with_bag / "timeseries.parquet")
    msgs = _messages(bag)
    assert set(msgs) == {t.name for t in TOPICS}
    ticks = np.rint(np.arange(8000) * 1e-3 * 1e9).astype(np.int64)
    firsts = ticks[::1000]  # each file's first tick: every held value again
    sent = ticks[np.isfinite(run[:, cols.index("seq_param_tx")])]
    assert 700 <= sent.size <= 900  # 100 Hz packets over 8 s
    ts = typestore()
    for topic in TOPICS:
        stamps = np.array([s for s, _ in msgs[topic.name]])
        assert np.all(np.diff(stamps) > 0), topic.name  # in time order, none twice
        if topic.publish == "tick":
            assert np.array_equal(stamps, ticks), topic.name  # one per tick, none lost
            continue
        if topic.publish == "sent":
            assert np.array_equal(stamps, np.union1d(sent, firsts)), topic.name
        values = Layout(ts, topic).decode([r for _, r in msgs[topic.name]])
        assert values is not None
        # as a reader holds them; the time series keeps the estimates as float32
        held = values[1][np.searchsorted(stamps, ticks, side="right") - 1].astype(np.float32)
        for j, name in enumerate(topic.columns):
            want = run[:, cols.index(name)].astype(np.float32)
            if not Layout(ts, topic).stamped:  # an integer: NaN is -1
                want = np.where(np.isfinite(want), want, -1.0)
            on = np.isin(ticks, stamps)
            assert np.array_equal(held[on, j], want[on], equal_nan=True), (topic.name, name)
            if topic.publish == "change":  # held between messages, the value is the record's
                assert np.array_equal(held[:, j], want, equal_nan=True), (topic.name, name)
    count = 0
    for f in sorted(bag.glob("*.mcap")):
        with f.open("rb") as fh:
            count += sum(1 for _ in make_reader(fh).iter_messages())
    assert count == sum(len(m) for m in msgs.values()) < 8000 * len(TOPICS) * 0.9
    assert len(list(bag.glob("*.mcap"))) == 8  # one file per second


def test_replay_of_the_bag_reproduces_the_runs_estimates_exactly(run_with_bag: Path,
                                                                 tmp_path: Path) -> None:
    from mmtele.analysis.timeseries import read_timeseries

    run, cols = read_timeseries(run_with_bag / "timeseries.parquet")
    for source in (run_with_bag / "bag", run_with_bag):  # the bag, and the run's Parquet
        out = tmp_path / source.name
        metrics, _ = replay_into(source, out, report=False)
        rep, rcols = read_timeseries(out / "timeseries.parquet")
        assert rep.shape[0] == run.shape[0]
        for name in ESTIMATES:
            assert np.array_equal(run[:, cols.index(name)], rep[:, rcols.index(name)],
                                  equal_nan=True), (source, name)
        assert metrics["replay"]["missing_samples"] == 0


def test_a_users_bag_replays_through_a_topic_map(run_with_bag: Path, tmp_path: Path) -> None:
    """The same measurements under other names, other frames and the finger force on x, written
    message by message by rosbags: the map and the axis option recover the same estimates."""
    from rosbags.highlevel import AnyReader
    from rosbags.rosbag2 import StoragePlugin, Writer

    ts = typestore()
    theirs = {t.name: f"/rig{t.name.replace('/', '_')}" for t in TOPICS}
    user = tmp_path / "user_bag"
    with AnyReader([run_with_bag / "bag"]) as reader, \
            Writer(user, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        conns = {c.topic: writer.add_connection(theirs[c.topic], c.msgtype, typestore=ts)
                 for c in reader.connections}
        for conn, stamp, raw in reader.messages():
            msg = ts.deserialize_cdr(raw, conn.msgtype)
            if hasattr(msg, "header"):
                msg.header.frame_id = "rig_frame"
            if conn.topic == "/force_sensor_ros/Force":
                f = msg.wrench.force
                f.x, f.y = f.y, 0.0
            writer.write(conns[conn.topic], stamp, ts.serialize_cdr(msg, conn.msgtype))
    with pytest.raises(BagError, match="--topic"):
        replay_into(user, tmp_path / "nomap", scenario="paper-squeeze", overrides=SHORT,
                    report=False)
    mapping = parse_topic_map([f"{ours}={t}" for ours, t in theirs.items()])
    replay_into(user, tmp_path / "mapped", scenario="paper-squeeze", overrides=SHORT,
                topic_map=mapping, finger_axis="x", report=False)
    from mmtele.analysis.timeseries import read_timeseries

    run, cols = read_timeseries(run_with_bag / "timeseries.parquet")
    rep, rcols = read_timeseries(tmp_path / "mapped" / "timeseries.parquet")
    for name in ESTIMATES:
        assert np.array_equal(run[:, cols.index(name)], rep[:, rcols.index(name)],
                              equal_nan=True), name


def _listed(bag: Path) -> list[str]:
    import yaml

    try:
        meta = yaml.safe_load((bag / "metadata.yaml").read_text(encoding="utf-8"))
    except (OSError, yaml.YAMLError):
        return []
    return list(meta["rosbag2_bagfile_information"]["relative_file_paths"])


def test_a_run_killed_mid_way_leaves_a_bag_both_readers_open(tmp_path: Path) -> None:
    from mcap.reader import make_reader

    out = tmp_path / "killed"
    cmd = [sys.executable, "-m", "mmtele.cli", "run", "paper", "--bag", "--no-report",
           "--no-progress", "--out", str(out)]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)
    bag = out / "bag"
    try:
        deadline = time.monotonic() + 120.0
        while len(_listed(bag)) < 3:  # three seconds recorded
            assert proc.poll() is None, "the run ended before it could be killed"
            assert time.monotonic() < deadline, "no bag appeared"
            time.sleep(0.05)
        os.killpg(proc.pid, signal.SIGKILL)
    finally:
        proc.wait(timeout=30)
    stamps = _read_all(bag)
    n = len(stamps["/force_sensor_ros/Force"])
    assert n >= 3000 and n == 1000 * len(_listed(bag))
    expected = np.rint(np.arange(n) * 1e-3 * 1e9).astype(np.int64)
    for topic in TOPICS:  # contiguous from the start: every tick, or each file's first and more
        s = np.sort(stamps[topic.name])
        if topic.publish == "tick":
            assert np.array_equal(s, expected), topic.name
        else:
            assert np.isin(expected[::1000], s).all() and s[-1] <= expected[-1], topic.name
    per_file = sum(1000 if t.publish == "tick" else 1 for t in TOPICS)
    for f in bag.glob("*.mcap"):
        with f.open("rb") as fh:
            assert sum(1 for _ in make_reader(fh).iter_messages()) >= per_file
    # what the kill cost: the file still open (a second); a file closed but not yet listed is
    # still read by the replay
    present = {f.name for f in bag.glob("*.mcap")}
    assert set(_listed(bag)) <= present and len(present) - len(_listed(bag)) <= 1
    assert len(list(bag.glob(".segment-*"))) <= 1
    assert main(["replay", str(out / "bag"), "--no-report", "--out", str(tmp_path / "r")]) == 0
    rep = json.loads((tmp_path / "r" / "metrics.json").read_text(encoding="utf-8"))
    assert rep["replay"]["ticks"] == 1000 * len(present)


def test_bad_recordings_are_named_errors(tmp_path: Path, run_with_bag: Path,
                                         capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["replay", str(tmp_path / "nowhere")]) == 2
    assert "neither a ROS 2 bag" in capsys.readouterr().err
    damaged = tmp_path / "damaged"
    damaged.mkdir()
    (damaged / "metadata.yaml").write_text("rosbag2_bagfile_information: [", encoding="utf-8")
    assert main(["replay", str(damaged)]) == 2
    assert "damaged" in capsys.readouterr().err
    broken = tmp_path / "broken"
    broken.mkdir()
    for f in (run_with_bag / "bag").iterdir():
        (broken / f.name).write_bytes(f.read_bytes()[: 200] if f.suffix == ".mcap"
                                      else f.read_bytes())
    assert main(["replay", str(broken)]) == 2
    assert "cannot read bag" in capsys.readouterr().err
    with pytest.raises(BagError, match="OURS=THEIRS"):
        parse_topic_map(["/force_sensor_ros/Force"])
    with pytest.raises(BagError, match="not one of ours"):
        parse_topic_map(["/nope=/x"])


def test_a_damaged_file_is_skipped_and_the_rest_replays(tmp_path: Path, run_with_bag: Path,
                                                        capsys: pytest.CaptureFixture[str]
                                                        ) -> None:
    from mcap.reader import make_reader

    bag = tmp_path / "one_bad"
    bag.mkdir()
    files = sorted((run_with_bag / "bag").iterdir())
    for f in files:
        (bag / f.name).write_bytes(f.read_bytes())
    victim = sorted(bag.glob("*.mcap"))[3]
    with victim.open("rb") as fh:
        chunk = make_reader(fh).get_summary().chunk_indexes[0]  # type: ignore[union-attr]
    data = bytearray(victim.read_bytes())
    at = chunk.chunk_start_offset + chunk.chunk_length // 2
    data[at:at + 64] = bytes(64)  # inside a compressed chunk
    victim.write_bytes(bytes(data))
    assert main(["replay", str(bag), "--no-report", "--out", str(tmp_path / "r")]) == 0
    err = capsys.readouterr().err
    assert f"skipped the damaged file {victim.name}" in err and "Traceback" not in err
    rep = json.loads((tmp_path / "r" / "metrics.json").read_text(encoding="utf-8"))
    assert rep["replay"]["skipped_files"] == [victim.name]
    assert rep["replay"]["ticks"] == 8000  # the grid spans the bag; the hole is held over
    # the held-over second is counted as missing, not as good samples
    assert rep["replay"]["rejected_samples"]["nan"] == 0  # a hold, not NaN: the gate saw none
    assert not (tmp_path / "r" / "scenario.recorded.yaml").exists()


def test_infinite_and_huge_samples_are_counted_by_kind(run_with_bag: Path, tmp_path: Path,
                                                       capsys: pytest.CaptureFixture[str]
                                                       ) -> None:
    from mmtele.analysis.timeseries import read_timeseries, write_timeseries

    rec, cols = read_timeseries(run_with_bag / "timeseries.parquet")
    i = cols.index("F1_meas")
    rec[100:110, i] = np.inf
    rec[200:205, i] = -np.inf
    rec[300:303, i] = 1e300
    rec[400:402, cols.index("w_meas")] = np.nan
    write_timeseries(tmp_path / "bad.parquet", rec, cols)
    assert main(["replay", str(tmp_path / "bad.parquet"), "--no-report", "--out",
                 str(tmp_path / "r")]) == 0
    out = capsys.readouterr().out
    assert "2 missing, 15 infinite, 3 out of range" in out
    m = json.loads((tmp_path / "r" / "metrics.json").read_text(encoding="utf-8"))
    assert m["counters"]["samples_rejected"]["total"] == {"nan": 2, "infinite": 15,
                                                          "out_of_range": 3}
    assert m["counters"]["samples_rejected"]["finger_force"]["infinite"] == 15
