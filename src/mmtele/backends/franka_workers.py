"""The two processes that talk to a Franka robot through pylibfranka: the arm's 1 kHz loop and the
gripper.

**Why processes.** pylibfranka's calls hold Python's GIL while they wait: a gripper ``move``
stalled every other thread of its process for its whole motion (831 ms, measured against
franky-sim), and ``readOnce`` holds it until the robot's next state. In the robot side's process
either would stall the side's tick, the link's threads and the handshake. So the arm's loop and
the gripper each run in a process of their own and meet the robot side in shared memory
(:class:`Slot`): the side reads the newest state and writes the newest command, never waiting.

**The arm's loop** (:func:`arm_main`) runs at the robot's own pace: ``readOnce`` returns each
robot cycle, with the time since the last (1 ms, more if this process was late). It commands a
Cartesian pose under the robot's internal Cartesian impedance
(``start_cartesian_pose_control(ControllerMode.CartesianImpedance)``): the impedance runs in the
robot's controller at 1 kHz on real-time hardware, whatever this host does, and a late command
repeats the robot's last one instead of leaving a torque loop open. The pose it sends is the
robot side's target through a limiter, per axis, one equation per line::

    v_want = clamp(v_ff + (p_target - p_c) / T, v_max)        T = 0.05 s
    a      = clamp((v_want - v_c) / dt, a_max)
    v_c    = v_c + a dt
    p_c    = p_c + v_c dt

so the commanded pose is continuous in velocity with bounded acceleration (a jerk of at most
``a_max / dt``), as libfranka's motion generators require. Its orientation is held at the
start's. A robot side that stops writing for ``stale_after`` (its process stalled, or died) gets
``p_target = p_c``, ``v_ff = 0``: the limiter brings the arm to rest within
``v^2 / (2 a_max)`` (25 mm at 0.5 m/s and 5 m/s^2). A robot side whose process is gone (its
parent pid changed) is taken as a stop: the arm comes to rest and control ends.

**Reflexes.** Before control the loop sets libfranka's collision thresholds and the Cartesian
impedance; a robot found in reflex mode is recovered once (``automatic_error_recovery``) before
control starts. A reflex during control (libfranka's ``ControlException``) ends the loop: it
records the error and does not resume. The robot side sees the state stop and the error, and
holds; a new ``mmtele robot`` recovers the robot as it starts.

**The gripper** (:func:`gripper_main`) has one connection (the robot serves one client): it
publishes the width when it is idle, and when the target width has moved by more than the
deadband it grasps at it, with the command's force limit (``grasp``, epsilons wide enough to
report any stop as success), or opens to it (``move``). libfranka's gripper calls block for the
motion, so no width is measured while the fingers move: the state says so (``moving``).
"""

from __future__ import annotations

import math
import os
import time
from typing import Any

import numpy as np

# -- the arm's state (the loop writes it), each a float64
A_SEQ = 0  # odd while being written (a seqlock)
A_CYCLES = 1  # robot cycles since control started [ms of the robot's clock]
A_P = 2  # O_T_EE's translation [m], 3
A_V = 5  # the end effector's velocity, J dq [m/s], 3
A_F = 8  # O_F_ext_hat_K's force: the environment's force on the end effector [N], 3
A_PC = 11  # the pose the loop commands [m], 3
A_STATUS = 14  # 0 starting, 1 controlling, 2 stopped, 3 reflex, 4 failed to connect
A_LATE = 15  # robot cycles the loop missed (readOnce said more than 1 ms)
A_STALE = 16  # cycles on which the robot side's command was stale
A_P0 = 17  # the pose at the start [m], 3
N_ARM = 20
# -- the arm's command (the robot side writes it)
C_SEQ = 0
C_COUNT = 1  # commands written
C_P = 2  # position target [m], 3
C_V = 5  # its velocity [m/s], 3
C_STOP = 8  # 1: come to rest and end
N_CMD = 9
# -- the gripper's state and command
G_SEQ = 0
G_WIDTH = 1  # [m], measured when idle
G_MOVING = 2  # 1 while a motion runs (no width then)
G_MOTIONS = 3
G_FAILED = 4  # motions that reported failure
G_STATUS = 5  # 0 starting, 1 ready, 2 stopped, 4 failed to connect
G_STAMP = 6  # when the width was read [s, perf_counter]
N_GRIP = 7
GC_SEQ = 0
GC_W = 1  # width target [m]
GC_F = 2  # force limit [N]
GC_STOP = 3
N_GCMD = 4

STATUS = {0: "starting", 1: "controlling", 2: "stopped", 3: "reflex", 4: "unreachable"}
TRACK_T = 0.05  # the limiter's position time constant [s]


class Slot:
    """A shared array written by one process and read by another, torn writes excluded by a
    sequence counter in entry 0 (odd while a write is under way)."""

    def __init__(self, arr: Any) -> None:
        self.arr = arr
        self.view = np.frombuffer(arr, dtype=np.float64)

    def write(self, values: dict[int, Any]) -> None:
        v = self.view
        v[0] += 1.0
        for i, x in values.items():
            if np.ndim(x):
                v[i:i + len(x)] = x
            else:
                v[i] = x
        v[0] += 1.0

    def read(self, out: np.ndarray | None = None) -> np.ndarray:
        """A consistent copy (retrying while a write is under way)."""
        v = self.view
        out = np.empty_like(v) if out is None else out
        for _ in range(1000):
            s0 = v[0]
            out[:] = v
            if s0 == v[0] and int(s0) % 2 == 0:
                return out
        return out


def arm_main(ip: str, realtime: bool, cfg: dict[str, Any], state_arr: Any,
             cmd_arr: Any, log: Any) -> None:
    """The arm's loop (a process of its own): until the command says stop, or a reflex."""
    import pylibfranka as pf

    state, cmd = Slot(state_arr), Slot(cmd_arr)
    try:
        robot = pf.Robot(ip, pf.RealtimeConfig.kEnforce if realtime else
                         pf.RealtimeConfig.kIgnore)
        s = robot.read_once()
        if s.robot_mode == pf.RobotMode.Reflex:
            log.put(f"the robot was in reflex ({s.last_motion_errors}); recovering once")
            robot.automatic_error_recovery()
        robot.set_collision_behavior(cfg["torque"], cfg["torque"], cfg["force"], cfg["force"])
        robot.set_cartesian_impedance(cfg["impedance"])
        model = robot.load_model()
    except Exception as exc:  # noqa: BLE001 - reported to the robot side, which says it
        log.put(f"cannot reach the Franka robot at {ip}: {exc}")
        state.write({A_STATUS: 4.0})
        return
    v_max, a_max, stale = cfg["v_max"], cfg["a_max"], cfg["stale_after"]
    c = np.zeros(N_CMD)
    parent = os.getppid()
    try:
        ctl = robot.start_cartesian_pose_control(pf.ControllerMode.CartesianImpedance)
        rs, _ = ctl.readOnce()
        pose = list(rs.O_T_EE)
        p0 = np.array(pose[12:15])
        p_c, v_c = p0.copy(), np.zeros(3)
        cycles, late, n_stale = 0, 0, 0
        last_count, fresh_at = -1.0, 0
        stopping = False
        state.write({A_P: p0, A_PC: p0, A_P0: p0, A_STATUS: 1.0, A_V: np.zeros(3)})
        while True:
            rs, period = ctl.readOnce()
            dt = max(period.to_sec(), 1e-3)
            step = int(round(dt * 1e3))
            cycles += step
            late += step - 1
            cmd.read(c)
            if c[C_COUNT] != last_count:
                last_count, fresh_at = c[C_COUNT], cycles
            stopping = stopping or c[C_STOP] > 0.0 or (cycles % 100 == 0
                                                       and os.getppid() != parent)
            if stopping or last_count < 0 or (cycles - fresh_at) * 1e-3 > stale:
                target, v_ff = p_c, np.zeros(3)
                n_stale += int(not stopping and last_count >= 0)
            else:
                target, v_ff = c[C_P:C_P + 3], c[C_V:C_V + 3]
            v_want = np.clip(v_ff + (target - p_c) / TRACK_T, -v_max, v_max)
            a = np.clip((v_want - v_c) / dt, -a_max, a_max)
            v_c = v_c + a * dt
            p_c = p_c + v_c * dt
            J = np.array(model.zero_jacobian(rs)).reshape(7, 6).T  # column-major (6, 7)
            v_ee = J[:3] @ np.array(rs.dq)
            done = stopping and float(np.abs(v_c).max()) < 1e-4
            state.write({A_CYCLES: cycles, A_P: rs.O_T_EE[12:15], A_V: v_ee,
                         A_F: rs.O_F_ext_hat_K[:3], A_PC: p_c, A_LATE: late,
                         A_STALE: n_stale})
            pose[12:15] = p_c.tolist()
            out = pf.CartesianPose(pose)
            out.motion_finished = done
            ctl.writeOnce(out)
            if done:
                break
        state.write({A_STATUS: 2.0})
    except Exception as exc:  # noqa: BLE001 - libfranka's reflexes are ControlExceptions
        log.put(f"the Franka robot stopped in a reflex: {exc}")
        state.write({A_STATUS: 3.0})


def gripper_main(ip: str, cfg: dict[str, Any], state_arr: Any, cmd_arr: Any,
                 log: Any) -> None:
    """The gripper (a process of its own): its width when idle, a motion when the target
    moves."""
    import pylibfranka as pf

    state, cmd = Slot(state_arr), Slot(cmd_arr)
    try:
        g = pf.Gripper(ip)
        w = float(g.read_once().width)
    except Exception as exc:  # noqa: BLE001
        log.put(f"cannot reach the Franka gripper at {ip}: {exc}")
        state.write({G_STATUS: 4.0})
        return
    state.write({G_WIDTH: w, G_STATUS: 1.0, G_STAMP: time.perf_counter()})
    c = np.zeros(N_GCMD)
    commanded = math.nan
    motions = failed = 0
    deadband, speed = cfg["deadband"], cfg["speed"]
    parent = os.getppid()
    while True:
        cmd.read(c)
        if c[GC_STOP] > 0.0 or os.getppid() != parent:  # told to, or the robot side is gone
            break
        target, force = float(c[GC_W]), float(c[GC_F])
        if c[GC_SEQ] > 0 and math.isfinite(target) and (
                not math.isfinite(commanded) or abs(target - commanded) > deadband):
            commanded = target
            state.write({G_MOVING: 1.0})
            try:
                ok = (g.grasp(target, speed, force, 0.1, 0.1) if target < w
                      else g.move(target, speed))
            except Exception as exc:  # noqa: BLE001 - a gripper error is counted and said
                ok = False
                log.put(f"the gripper's motion to {target * 1e3:.1f} mm failed: {exc}")
            motions += 1
            failed += int(not ok)
        try:
            w = float(g.read_once().width)
        except Exception:  # noqa: BLE001
            time.sleep(0.001)
            continue
        state.write({G_WIDTH: w, G_MOVING: 0.0, G_MOTIONS: motions, G_FAILED: failed,
                     G_STAMP: time.perf_counter()})
    state.write({G_STATUS: 2.0})


__all__ = ["STATUS", "Slot", "arm_main", "gripper_main"]
