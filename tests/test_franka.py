"""The robot side on a Franka robot through pylibfranka, end to end, against the stand-in
(franky-sim with a 300 g block on a pedestal and a pad sensor on ROS 2, on loopback): a scripted
operator grasps the block, the stand-in takes the pedestal away, the operator carries the block in
circles and then goes away. Everything asserted is on the robot side's own record and counters
(the robot's clock: a tick per robot cycle), nothing on the wall clock."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("pylibfranka")
pytest.importorskip("franky_sim")
pytest.importorskip("cyclonedds")
pytest.importorskip("zenoh")

from mmtele.analysis.timeseries import read_timeseries  # noqa: E402
from mmtele.runtime.sides import warm_up  # noqa: E402
from mmtele.scenario import load_scenario  # noqa: E402

EXE = [sys.executable, "-m", "mmtele.cli"]
DOMAIN = 41  # a ROS 2 domain of this test's own
HOST = "127.0.41.1"  # and a loopback address (franky-sim serves libfranka's fixed ports)
MASS = 0.300  # the stand-in's block [kg]
ROBOT_S = 300.0  # the robot side's longest run [s of the robot's clock]; stopped before
LOSE_AT = 9000  # the robot side's ticks before the operator side may be killed
CIRCLES_SEQ = 26000  # and the operator's command that must have come first: 14 s of circles
AFTER = 3000  # the robot side's ticks after that, before it is stopped


def _record(path: Path) -> dict[str, np.ndarray]:
    rec, cols = read_timeseries(path)
    return {c: rec[:, i] for i, c in enumerate(cols)}


def _wait_for_rows(journal: Path, rows: int, proc: subprocess.Popen[bytes],
                   timeout: float, seq: float = 0.0) -> int:
    """Until the robot side's journal holds ``rows`` rows and has taken the operator's command
    ``seq``; returns its rows."""
    from mmtele.analysis.timeseries import read_journal

    deadline = time.time() + timeout
    while time.time() < deadline and proc.poll() is None:
        try:
            got, cols = read_journal(journal)
            taken = got[:, list(cols).index("seq_cmd_rx")]
            if got.shape[0] >= rows and np.nanmax(taken, initial=-1.0) >= seq:
                return int(got.shape[0])
        except Exception:  # noqa: BLE001 - not written yet
            pass
        time.sleep(0.5)
    raise AssertionError(f"the robot side did not reach {rows} rows and command {seq}")


def _wait_for(proc: subprocess.Popen[str], text: str, timeout: float) -> None:
    deadline = time.time() + timeout
    assert proc.stdout is not None
    while time.time() < deadline:
        line = proc.stdout.readline()
        if text in line:
            return
        if proc.poll() is not None:
            break
    raise AssertionError(f"the stand-in did not say {text!r}")


@pytest.fixture(scope="module")
def franka_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("franka")
    warm_up(load_scenario("franka-standin"))  # compiled once, before the processes start
    standin = subprocess.Popen([sys.executable, "-m", "mmtele.tools.franka_standin",
                                "--domain", str(DOMAIN), "--hostname", HOST],
                               stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    procs = []
    try:
        _wait_for(standin, "franka stand-in: robot at", 120.0)
        start_at = time.time() + 10.0
        common = ["franka-standin", "--start-at", repr(start_at)]
        robot = subprocess.Popen(EXE + ["robot", *common, "--backend", "franka", "--robot-ip",
                                        HOST, "--set", f"ros2.domain_id={DOMAIN}",
                                        "--duration", str(ROBOT_S), "--out", str(out)],
                                 stdout=subprocess.DEVNULL, stderr=open(out / "robot.log", "w"))
        operator = subprocess.Popen(EXE + ["operator", *common, "--duration", "300",
                                           "--out", str(out / "op")], stdout=subprocess.DEVNULL,
                                    stderr=subprocess.DEVNULL)
        procs = [robot, operator]
        # the robot side ticks on franky-sim's clock, which runs from a tenth of real time (a
        # loaded host) to faster than it (MuJoCo 4.1, a quiet one), and the operator side on
        # the wall clock: the operator is killed once the robot side has recorded LOSE_AT
        # ticks and taken the operator's command CIRCLES_SEQ, and the robot side is stopped
        # AFTER ticks later
        at = _wait_for_rows(out / "robot.rows", LOSE_AT, robot, 400.0, CIRCLES_SEQ)
        operator.kill()
        _wait_for_rows(out / "robot.rows", at + AFTER, robot, 400.0)
        robot.send_signal(signal.SIGTERM)  # as a user's Ctrl-C: it stops and writes its files
        assert robot.wait(timeout=120) == 0, (out / "robot.log").read_text()
    finally:
        for p in [*procs, standin]:
            if p.poll() is None:
                p.terminate()
                try:
                    p.wait(timeout=10)
                except subprocess.TimeoutExpired:
                    p.kill()
    return out


def test_the_arm_follows_the_operator_and_stops_when_it_is_lost(franka_run: Path) -> None:
    s = json.loads((franka_run / "robot.json").read_text())
    be = s["backend"]
    why = (be, s["clock"]["missed_deadlines"])
    # a tick per robot cycle: the side waited for each new state. A host that stalls the
    # stand-in for longer than the backend's WAIT (50 ms of the wall clock) gives a tick the
    # newest state again, counted: two in 14,000 on a loaded CI machine, so rare is the claim
    assert be["ticks_without_a_new_state"] <= 0.002 * s["clock"]["ticks"], why
    # the arm's loop late for franky-sim's next cycle: 1-2 in 12,000 ticks beside two and four
    # busy processes, 370 in 12,120 (3 %) on a host running at half its speed; a loop that
    # could not keep the pace would be late on most
    assert be["cycles_late"] < 0.05 * s["clock"]["ticks"], why
    assert be["arm"] == "stopped" and be["messages"] == []  # no reflex, no error
    r = _record(franka_run / "robot.parquet")
    p = np.column_stack([r[f"p_ee_{a}_meas"] for a in "xyz"])
    target = np.column_stack([r[f"p_cmd_{a}_rx"] for a in "xyz"])
    # the operator's circles, followed: 30 mm circles, the arm within 2 mm of the robot side's
    # target at the best lag, and that lag below 150 ms. The operator side moves on the wall
    # clock and the arm on franky-sim's, which a loaded host slows: the circles come faster in
    # the arm's own time (5 commands a robot tick quiet, more under load), and a tracker's
    # error at its best lag grows as the target's acceleration does. The scenario's 0.1 Hz
    # circles, quiet: 0.14 mm at 0.31 m/s^2. At 0.25 Hz beside two busy processes the target
    # reached 5.19 m/s^2 and the arm 4.73 mm, where the stand-in's stalls also cost the arm's
    # loop. So the 2 mm hold up to 1.5 m/s^2 in the robot's clock and grow in proportion
    # beyond: a controller that fails misses the 30 mm circles by tens of mm
    seq = r["seq_cmd_rx"]
    lost = int(np.flatnonzero(np.diff(seq) != 0)[-1]) + 1  # the last command taken
    assert lost > 0.8 * LOSE_AT
    move = (seq >= 12000) & (np.arange(len(seq)) < lost)  # the circles, ramped up
    assert move.sum() > 1000 and np.ptp(target[move, 0]) > 0.04
    errs = []
    for lag in range(0, 150, 5):
        i = np.flatnonzero(move)
        errs.append(np.sqrt(np.mean(np.sum((p[i] - target[i - lag]) ** 2, axis=1))))
    from scipy.signal import savgol_filter

    acc = savgol_filter(target, 101, 3, deriv=2, delta=1e-3, axis=0)[move]
    acc_rms = float(np.sqrt(np.mean(np.sum(acc ** 2, axis=1))))  # [m/s^2, the robot's clock]
    assert min(errs) < 2e-3 * max(1.0, acc_rms / 1.5), (errs, acc_rms)
    print(f"tracking: {1e3 * min(errs):.2f} mm RMS at a lag of {int(np.argmin(errs)) * 5} ticks,"
          f" the target at {acc_rms:.2f} m/s^2 RMS in the robot's clock")
    # the operator gone: the robot side notices within its link timeout (its own ticks) and
    # brings the target to rest at its stop deceleration, so the arm stops within what the
    # speed it had allows (plus 50 ms of the arm's lag and 2 mm), and it stays at rest
    sc = load_scenario("franka-standin")
    v = np.column_stack([r[f"v_ee_{a}_meas"] for a in "xyz"])
    speed = float(np.linalg.norm(v[lost]))
    bound = (speed * (sc.link_timeout + 0.05) + speed ** 2 / (2 * sc.safety.stop_deceleration)
             + 0.002)
    after = p[lost:]
    assert len(after) > 1500
    assert np.max(np.linalg.norm(after - after[0], axis=1)) < bound, bound
    print(f"operator lost at tick {lost}: the arm at {1e3 * np.linalg.norm(v[lost]):.1f} mm/s "
          f"moved {1e3 * np.max(np.linalg.norm(after - after[0], axis=1)):.2f} mm after")
    assert np.max(np.linalg.norm(v[-500:], axis=1)) < 2e-3
    assert s["safety"]["operator_lost"] is True


def test_the_gripper_grasps_and_the_estimators_run_on_the_robots_signals(
        franka_run: Path) -> None:
    s = json.loads((franka_run / "robot.json").read_text())
    be = s["backend"]
    r = _record(franka_run / "robot.parquet")
    w, f1 = r["w_meas"], r["F1_meas"]
    k = np.arange(len(w))  # the robot side's ticks: its clock, a robot cycle each
    # the fingers closed from 80 mm onto the 50 mm block and press it (the pad sensor's topic)
    assert np.nanmax(w[k < 500]) > 0.075
    seq = r["seq_cmd_rx"]
    lost = int(np.flatnonzero(np.diff(seq) != 0)[-1]) + 1  # the last command taken
    grasped = (k > 2000) & (k < lost)
    assert 0.046 < np.nanmedian(w[grasped & np.isfinite(w)]) < 0.0505
    # the pad's topic gives a sample a tick; one that came late (a loaded host) is no sample,
    # refused and counted, never a wrong number: rare, and the rest press the block
    assert np.mean(np.isfinite(f1[grasped])) > 0.95
    assert np.nanmedian(f1[grasped]) > 1.0
    assert be["gripper_motions"] >= 1 and be["gripper_motions_failed"] == 0
    # no width while the fingers move: those samples were refused, and counted
    assert be["ticks_without_width"] > 0
    assert s["samples_rejected"]["grip_width"]["nan"] == be["ticks_without_width"]
    assert s["finger_force_topic"]["taken"] > 1000
    # the wrist force is the block's weight once the pedestal is gone, and the mass estimate
    # from it is the block's, within 10 %
    fz = r["f_wrist_z_meas"]
    carry = (seq >= 12000) & (k < lost)
    assert abs(np.median(fz[carry]) - MASS * 9.81) < 0.1 * MASS * 9.81
    m = np.median(r["m_x_hat"][carry])
    assert abs(m - MASS) < 0.1 * MASS, m
    print(f"grasp: width {1e3 * np.nanmedian(w[grasped & np.isfinite(w)]):.2f} mm, pad "
          f"{np.nanmedian(f1[grasped]):.2f} N; wrist z {np.median(fz[carry]):.3f} N; mass "
          f"{1e3 * m:.1f} g; {be['ticks_without_width']} of {len(w)} ticks without a width")
    # the flexible estimator ran on those samples (its figures are not asserted: a Franka Hand
    # gives no width while it moves, docs/hardware.md)
    assert np.all(np.isfinite(r["K_hat"][k > 3000]))


def test_the_robot_side_reports_its_own_run(franka_run: Path) -> None:
    # its estimates against its own measurements, as for a rig's recording (no truth)
    rep = franka_run / "robot-report"
    assert (rep / "report.html").is_file() and (rep / "parameters.png").is_file()
    m = json.loads((rep / "metrics.json").read_text())
    assert m["inertial"]["x"]["mass_final_kg"] == pytest.approx(MASS, rel=0.1)
