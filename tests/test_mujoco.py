"""The MuJoCo backend: a Panda with its hand holding a flexcomp block. It speaks the seam as the
simulated robot does, the grasp holds, the flange force after tool compensation is the object's
m (a - g), and on a short squeezed-and-carried case the estimators reach the batch reference.
Skipped only where the mujoco extra is missing (``make test`` installs it)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

pytest.importorskip("mujoco")
pytest.importorskip("gymnasium_robotics")

from mmtele.backends.mujoco_robot import MujocoRobot  # noqa: E402
from mmtele.backends.mujoco_scene import ObjectSpec  # noqa: E402
from mmtele.cli import main  # noqa: E402
from mmtele.record import Col  # noqa: E402
from mmtele.scenario import load_scenario  # noqa: E402
from mmtele.seam import N_RCMD, N_RMEAS, RobotCommand, RobotMeasurement  # noqa: E402
from mmtele.simulation import build  # noqa: E402
from mmtele.simulation.general import GeneralRun  # noqa: E402

SHORT = "mujoco-short"


@pytest.fixture(scope="module")
def short_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("mujoco") / "run"
    assert main(["run", SHORT, "--out", str(out), "--no-progress"]) == 0
    return out


def _robot(count: int = 2) -> MujocoRobot:
    sc = load_scenario("paper", ["estimation.beside=null"])
    return MujocoRobot(ObjectSpec(count=count), build(sc, keep=False).robot.sensors, sc.dt,
                       home=(0.45, 0.0, 0.35))


def test_the_backend_speaks_the_seam_as_the_simulated_robot_does() -> None:
    sc = load_scenario("paper", ["duration=0.3", "estimation.beside=null",
                                 "analysis.inertial_windows={}", "analysis.flexible_windows={}",
                                 "operator.motion=[]"])
    native = build(sc)
    rec_native = GeneralRun(native).run()
    sim = build(sc)
    robot = _robot()
    robot.prepare(sc.operator.hold_width, 70.0)
    rec_mj = GeneralRun(sim, robot=robot).run()
    meas = np.zeros(N_RMEAS)
    robot.read(300, meas)
    cmd = sim.robot_side.control.cmd
    assert cmd.shape == (N_RCMD,) and meas.shape == (N_RMEAS,)
    robot.write(300, cmd, meas)
    assert np.isfinite(meas).all()
    for name in ("F1_meas", "w_meas", "p_ee_z_meas", "f_wrist_z_meas", "K_hat", "m_z_hat"):
        a, b = rec_native[:, Col[name.upper()]], rec_mj[:, Col[name.upper()]]
        assert np.isfinite(a).all() and np.isfinite(b).all(), name
    # the same command layout reaches the arm: it holds the start position within 2 mm
    p = rec_mj[:, Col.P_EE_X_MEAS:Col.P_EE_Z_MEAS + 1]
    assert np.abs(p - np.array(sc.robot.start_position)).max() < 0.002
    assert meas[RobotMeasurement.W] == pytest.approx(cmd[RobotCommand.W], abs=1.5e-3)


def test_after_tool_compensation_the_flange_force_is_the_objects_load() -> None:
    """In the band the robot side's filters pass (10 Hz): the flexcomp's vertices chatter at the
    tick's rate (about 1 N RMS along the closing axis, in both the flange force and the object's
    acceleration), which the comparison filters out with the same low-pass."""
    from scipy.signal import butter, sosfiltfilt

    robot = _robot()
    robot.prepare(0.054, 70.0)
    home = robot.home.copy()
    zero = np.zeros(3)
    f, a = [], []
    for k in range(3000):  # a 0.5 Hz circle of 50 mm radius
        t = k * robot.dt
        w = 2 * np.pi * 0.5
        p = home + 0.05 * np.array([np.sin(w * t), 1 - np.cos(w * t), 0.0]) * min(1.0, t)
        robot._step(p, zero, 0.054, 70.0)
        robot._sense()
        f.append(robot.wrist_force)
        a.append(robot.object_acceleration)  # the object's centre, second difference
    sos = butter(2, 10.0, fs=1.0 / robot.dt, output="sos")
    f_band = sosfiltfilt(sos, np.array(f), axis=0)[500:]
    load = robot.m_obj * (np.array(a) - np.array([0.0, 0.0, -9.81]))
    load_band = sosfiltfilt(sos, load, axis=0)[500:]
    rms = np.sqrt(np.mean((f_band - load_band) ** 2, axis=0))
    swing = np.sqrt(np.mean((load_band - load_band.mean(axis=0)) ** 2, axis=0))
    assert np.all(rms < 0.02), rms  # [N]
    assert np.all(swing[:2] > 0.1)  # the load varied: 0.3 kg at about 0.5 m/s^2
    assert abs(float(f_band[:, 2].mean()) - robot.m_obj * 9.81) < 0.01


def test_the_grasp_holds_and_the_estimators_reach_the_reference(short_run: Path) -> None:
    m = json.loads((short_run / "metrics.json").read_text())
    assert m["counters"]["backend"] == "mujoco"
    assert np.isfinite(m["counters"]["lift_slide_mm"])  # how far the block slid in the lift
    assert m["tracking"]["slip_fraction"] == 0.0
    f1 = pq.read_table(short_run / "timeseries.parquet", columns=["F1_true"]).column(0)
    assert float(np.min(f1.to_numpy())) > 1.0  # never out of contact while held
    ref = m["reference"]
    assert ref["explained_pct"] > 95.0
    flex = m["flexible"]["squeezed"]
    assert abs(flex["K_error_pct"]["final"]) < 2.0
    assert abs(flex["n_error_pct"]["final"]) < 2.0
    inert = m["inertial"]["x"]
    assert abs(inert["mass_final_kg"] - 0.305) < 0.01 * 0.305
    assert m["validation"]["flexible"]["stretches"] >= 1
    page = (short_run / "report.html").read_text()
    assert "batch least-squares Hunt-Crossley fit" in page
    frames = m["counters"]["frames"]  # the robot pictured, or the reason it could not be
    if frames == "mujoco_frames.png":
        assert (short_run / frames).stat().st_size > 20_000 and 'src="mujoco_frames.png"' in page
    else:
        assert frames.startswith("not rendered") and "No pictures of the robot" in page


def test_the_live_robot_side_on_mujoco_is_the_in_process_one() -> None:
    """``mmtele robot --backend mujoco``: the live robot side ticked in lockstep with a live
    operator side records, to the bit, what the in-process run on the same MuJoCo robot records,
    and sends the same parameter packets."""
    from mmtele.record import COLUMNS
    from mmtele.simulation.mujoco_run import MujocoSimulation
    from test_sides import BACK, MOTION, NOT_COMPARED, _lockstep

    sc = load_scenario("live", ["duration=1.5", f"channel.backward.delay={BACK} ms",
                                "robot.backend=mujoco", *MOTION])
    _op, robot, sent = _lockstep(sc)
    assert robot.backend is not None and len(sent) > 50
    ref = MujocoSimulation(sc, keep=True).run().record
    live = robot.rows(0, sc.n_ticks)
    compared = 0
    for i, name in enumerate(COLUMNS):
        if name in NOT_COMPARED or np.isnan(live[:, i]).all():
            continue  # the operator side's columns are in its own record
        np.testing.assert_array_equal(live[:, i], ref[:, i], err_msg=name)
        compared += 1
    assert compared > 40
    assert np.isfinite(live[:, Col.F1_TRUE]).all()  # MuJoCo's truth, written live too


def test_view_is_refused_in_one_line_without_a_display_or_a_mujoco_robot(
        monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str],
        tmp_path: Path) -> None:
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    for argv, says in (([SHORT], "--view needs a display"),
                       (["paper"], "--view shows a robot on an engine that draws it (mujoco); "
                        "scenario paper runs robot.backend: sim")):
        assert main(["run", *argv, "--view", "--out", str(tmp_path / "v")]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and says in err[0], err
        assert not (tmp_path / "v").exists()  # refused before anything was written
