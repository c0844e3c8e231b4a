"""The live runtime on loopback: two processes over Zenoh with the relay, the operator side
fading out when the robot side dies and taking it back when it returns, and the robot side holding
when the operator side dies. Real processes, bounded in time; nothing timed is asserted."""

from __future__ import annotations

import json
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("zenoh")

from journals import wait_for_rows  # noqa: E402
from mmtele.analysis.timeseries import read_timeseries  # noqa: E402
from mmtele.runtime.commands import teleop  # noqa: E402
from mmtele.runtime.sides import warm_up  # noqa: E402
from mmtele.scenario import load_scenario  # noqa: E402

EXE = [sys.executable, "-m", "mmtele.cli"]


def _port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


LEAD = 8.0
"""Seconds between starting the side processes and their common start [s]: a side needs about
4.5 s on a two-core machine to import and load its compiled code, and one that starts late
records fewer ticks before the kill the tests time by the wall clock."""


def _side(which: str, out: Path, duration: float, start_at: float, net: list[str],
          ) -> subprocess.Popen[bytes]:
    return subprocess.Popen(EXE + [which, "--duration", str(duration), "--out", str(out),
                                   "--start-at", repr(start_at), *net,
                                   *(["--no-report"] if which == "robot" else [])],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


def test_two_processes_over_the_relay_estimate_as_one_process_does(tmp_path: Path) -> None:
    s = teleop("live", [], 10.0, 0.1, tmp_path, report=False)
    robot_p, op_p = s["sides"]["robot"], s["sides"]["operator"]
    from mmtele.analysis.timeseries import read_scenario

    # the folder carries a valid scenario as long as the run, so mmtele report can redraw it
    assert 0.0 < read_scenario(tmp_path / "scenario.yaml").duration <= 10.0
    # a command every tick once the handshake (through the relay's 100 ms) has agreed the
    # session, by the operator side's own counters (how many ticks the handshake takes depends
    # on the machine's load: 287 when two suites and a study shared the two cores)
    ticks = op_p["clock"]["ticks"]
    assert op_p["commands_sent"] + op_p["ticks_without_session"] == ticks
    assert op_p["commands_sent"] > 0 and op_p["link"]["sessions_agreed"] >= 1
    # the link carries the traffic both ways (how much of it arrives while the peer still runs
    # depends on this machine's stalls, so the bound is loose)
    assert robot_p["commands_accepted"] >= 0.8 * op_p["commands_sent"]
    assert op_p["params_accepted"] >= 0.8 * robot_p["params_sent"]
    # a frame of an earlier session is refused, and counted, only if the operator side had to
    # agree a new one (a stall long enough to look like a lost robot side); nothing else
    rejected = dict(robot_p["commands_rejected"])
    assert sum(v for k, v in rejected.items() if k != "other_session") == 0
    assert rejected["other_session"] == 0 or op_p["link"]["sessions_agreed"] > 1
    est = s["estimates"]
    why = (est, op_p["link"], op_p["clock"]["missed_deadlines"],
           robot_p["clock"]["missed_deadlines"])  # what a failure needs to be understood
    assert abs(est["K"]["difference_pct"]) < 2.0 and abs(est["n"]["difference_pct"]) < 1.0, why
    assert abs(est["m_x"]["difference_pct"]) < 2.0
    # the bag holds one message per tick on every sensor's and the device's topic: on
    # /omega_x/pose, stamped k h, the operator side's k-th command
    from rosbags.highlevel import AnyReader

    with AnyReader([tmp_path / "bag"]) as reader:
        conn = next(c for c in reader.connections if c.topic == "/omega_x/pose")
        stamps = [t for _, t, _ in reader.messages(connections=[conn])]
    assert len(stamps) == 10000 == s["bag"]["messages_per_topic"]["/omega_x/pose"]
    assert stamps == [int(round(k * 1e6)) for k in range(len(stamps))]
    # and the bag's sequence numbers are those the processes sent and used
    from mmtele.bag.messages import typestore

    ts, seqs = typestore(), {}
    with AnyReader([tmp_path / "bag"]) as reader:
        for conn in reader.connections:
            if conn.topic.endswith("_seq"):
                seqs[conn.topic] = np.array([ts.deserialize_cdr(r, conn.msgtype).data
                                             for _, _, r in reader.messages(connections=[conn])])
    assert np.array_equal(seqs["/omega_x/command_seq"], np.arange(10000))  # every command
    sent_params = seqs["/omega_passive_node/param_seq"]
    assert np.array_equal(sent_params[sent_params >= 0], np.arange(1, robot_p["params_sent"] + 1))
    for topic, sent in (("/omega_passive_node/command_seq", np.arange(10000)),
                        ("/omega_x/param_seq", sent_params[sent_params >= 0])):
        used = seqs[topic][seqs[topic] >= 0]
        assert np.all(np.diff(used) >= 0) and np.isin(used, sent).all(), topic  # newest only
    link = s["link"]
    assert link["commands"]["used"] <= robot_p["commands_accepted"]
    assert link["commands"]["used_but_not_sent"] == link["parameters"]["used_but_not_sent"] == 0
    # the relay holds each frame 50 ticks of its own clock: no command can be followed sooner
    # than that after it was sent (a loaded machine only adds to it, so no upper bound)
    assert link["commands"]["sent_to_use_p50_ms"] >= 45.0
    for side in (robot_p, op_p):  # reported, not asserted beyond being there
        assert side["clock"]["ticks"] == 10000 and side["clock"]["cpu_cost"]["p50_us"] > 0.0


def test_the_operator_side_fades_when_the_robot_side_dies_and_resumes(tmp_path: Path) -> None:
    warm_up(load_scenario("live"))
    ep = f"tcp/127.0.0.1:{_port()}"
    t0 = time.time() + LEAD
    # the operator side runs until the test stops it: on a loaded machine the second robot side
    # may take many seconds to start, and it must find the operator side still running
    op_p = _side("operator", tmp_path / "m", 120.0, t0, ["--listen", ep])
    first = _side("robot", tmp_path / "s1", 12.0, t0, ["--connect", ep])
    try:
        # killed once it has run 3 s by its own clock (its journal says how far it is): on a
        # loaded machine that is later than 3 s of wall time, and the checks below follow it
        wait_for_rows(tmp_path / "s1" / "robot.rows", 3000)
        first.send_signal(signal.SIGKILL)
        first.wait(timeout=10)
        second_at = max(t0 + 7.0, time.time() + 1.5)
        second = _side("robot", tmp_path / "s2", 4.0, second_at, ["--connect", ep])
        assert second.wait(timeout=100) == 0
        op_p.send_signal(signal.SIGTERM)  # a stopped side writes everything, as at its end
        assert op_p.wait(timeout=40) == 0
    finally:
        for p in (op_p, first):
            if p.poll() is None:
                p.kill()
    # the robot side killed at 3 s left its journal: every tick up to its last block
    from mmtele.analysis.timeseries import read_journal

    rows, jcols = read_journal(tmp_path / "s1" / "robot.rows")
    assert rows.shape[0] >= 3000 and not (tmp_path / "s1" / "robot.parquet").exists()
    assert np.isfinite(rows[:, jcols.index("K_hat")]).all()
    from mmtele.runs import replay_into  # and the estimators replay over it to the bit

    replay_into(tmp_path / "s1" / "robot.rows", tmp_path / "replayed", report=False)
    again, acols = read_timeseries(tmp_path / "replayed" / "timeseries.parquet")
    # (a run folder keeps estimates in float32: the journal's, rounded the same way)
    assert np.array_equal(again[:, acols.index("K_hat")],
                          rows[:, jcols.index("K_hat")].astype(np.float32))
    m = json.loads((tmp_path / "m" / "operator.json").read_text())
    loss = m["link_loss"]
    # the kill (a stall of this machine may add a brief loss of its own: each is handled the
    # same way, and counted)
    # The loss is the last one detected before the second robot side was heard, with no
    # recovery between. Neither side's clock dates the kill for the other: on a loaded machine
    # the robot side's loop ran 1.4 s behind the operator side's (its last journal row at
    # 3.25 s of its clock, the loss detected at 4.63 s of the operator's), and a stall just
    # before the kill can begin the loss early, which then runs on into the kill
    back = [r for r in loss["recovered_s"] if r > second_at - t0 - 0.5]  # the second one
    assert back, loss
    before = [j for j, d in enumerate(loss["detected_s"]) if d < back[0]]
    assert before, loss
    i = before[-1]
    assert not [r for r in loss["recovered_s"] if loss["detected_s"][i] < r < back[0]], loss
    # to zero within 100 ms of detection: 100 ticks of the side's clock (in wall time too, unless
    # this machine stalls during the fade; the report gives both)
    assert loss["fade_after_detection_ticks"][i] <= 100
    assert loss["fade_after_detection_ms"][i] is not None
    rec, cols = read_timeseries(tmp_path / "m" / "operator.parquet")
    t = rec[:, cols.index("t")]
    gain = rec[:, cols.index("fade_gain_render")]
    assert np.all(gain[(t > loss["faded_to_zero_s"][i] + 0.01) & (t < back[0])] == 0.0)
    assert np.any(gain[t > back[0] + 0.2] == 1.0)  # back to full force
    assert m["params_accepted"] > 0
    # no jump, however the machine stalled: the render's slew limit, per tick of the side's clock
    # (the record keeps float32: a few ulps of the force beside the step)
    sc = load_scenario("live")
    step = np.abs(np.diff(rec[:, cols.index("F_finger_render")].astype(np.float64)))
    assert step.max() <= sc.operator_side.grip_force_rate_max * sc.dt + 1e-5, \
        (step.max(), m["clock"])
    # it said so, and agreed a new session with the new robot side
    w = m["link"]["warnings"]
    assert any("nothing from the robot side" in x for x in w)
    assert any("heard again" in x for x in w) and m["link"]["sessions_agreed"] >= 2


def test_the_robot_side_stops_and_holds_when_the_operator_side_dies(tmp_path: Path) -> None:
    warm_up(load_scenario("live"))
    ep = f"tcp/127.0.0.1:{_port()}"
    t0 = time.time() + LEAD
    robot_p = _side("robot", tmp_path / "s", 12.0, t0, ["--listen", ep])
    op_p = _side("operator", tmp_path / "m", 12.0, t0, ["--connect", ep])
    try:
        # killed once it has driven 3 s by its own clock (its journal says how far it is): on a
        # loaded machine the sides may start late, and a kill timed by the wall clock could come
        # before the operator side ever drove
        wait_for_rows(tmp_path / "m" / "operator.rows", 3000)
        op_p.send_signal(signal.SIGKILL)
        op_p.wait(timeout=10)
        assert robot_p.wait(timeout=40) == 0
    finally:
        for p in (robot_p, op_p):
            if p.poll() is None:
                p.kill()
    s = json.loads((tmp_path / "s" / "robot.json").read_text())
    assert s["commands_accepted"] > 1000 and s["longest_hold_without_commands_s"] > 3.5
    rec, cols = read_timeseries(tmp_path / "s" / "robot.parquet")
    sc = load_scenario("live")
    t = rec[:, cols.index("t")]
    seq = rec[:, cols.index("seq_cmd_rx")]
    heard = t[np.flatnonzero(np.diff(seq) != 0)[-1] + 1]  # the last command, by the side's clock
    after = t > heard + sc.link_timeout + 1.0
    for name in ("w_cmd_rx", "p_cmd_x_rx", "p_cmd_y_rx", "p_cmd_z_rx"):
        held = rec[after, cols.index(name)]
        assert np.all(held == held[0]), name  # the last command, held: no closing further
    w = rec[after, cols.index("w_true")]
    assert w.max() - w.min() < 1e-4  # the gripper settles and stays
    # the arm stopped within the documented distance of where it was when the robot side found
    # its operator lost: the reference's stopping distance plus the impedance's lag
    from mmtele.robot.limiter import stop_distance

    lost = int(np.searchsorted(t, heard + sc.link_timeout, side="right"))
    ref = rec[:, [cols.index(f"p_cmd_{a}_rx") for a in "xyz"]]
    p = rec[:, [cols.index(f"p_ee_{a}_true") for a in "xyz"]]
    u = np.linalg.norm(ref[lost] - ref[lost - 1]) / sc.dt
    moved = np.max(np.linalg.norm(p[lost:] - p[lost], axis=1))
    assert moved <= stop_distance(u, sc.safety.stop_deceleration, sc.dt) + 2e-3
    assert s["safety"]["operator_lost"] and s["safety"]["reflex"] == "none"
    assert any("nothing from the operator side" in w for w in s["link"]["warnings"])
