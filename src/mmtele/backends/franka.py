"""A Franka robot as a robot backend, through pylibfranka (the franka extra).

:class:`FrankaRobot` speaks the seam's rows (:mod:`mmtele.seam`) and nothing else: it
reads the arm's and the gripper's newest state from their processes
(:mod:`mmtele.backends.franka_workers`) and writes them the command. What it measures, each
tick:

- the end effector's position, ``O_T_EE``'s translation [m], and velocity, ``J(q) dq`` [m/s];
- the wrist force: ``-O_F_ext_hat_K`` [N], the force the hand exerts on what it holds (libfranka
  estimates the external wrench from the joint torques, after the hand's own load);
- the gripper's width [m] from ``Gripper.read_once``; none while the fingers move (the
  gripper's calls block for the motion), so the width sample is NaN then and the gate refuses
  it;
- the finger force from a ROS 2 topic (``sensors.finger_force.source: ros2``): the Franka Hand
  measures none.

**Frames.** The robot side's world frame ``W`` is the robot's base frame ``O`` shifted so that
``robot.start_position`` is where the end effector is when control starts: ``p_O = p_W -
start_position + p_O(start)``. Orientation is held at the start's.

**Timing: the robot is the clock.** The arm's loop runs at the robot's pace; each tick of the
robot side waits (up to ``WAIT``) for the state of the robot's next cycle, so a tick's samples
are one robot cycle apart and the estimators' derivatives are in the robot's time. On a real
arm that is 1 kHz. franky-sim steps MuJoCo slower than real time (0.25x to 0.4x on a 2-core
machine), so against it the side ticks slower than its own clock, which counts the ticks as
late. A side slower than its robot takes the newest state and skips the cycles between: the
measurement's stamp is the robot's cycle, and the side's filters take the rates per unit of the
robot's time from it (:func:`mmtele.robot.processing.note_span`), not per tick. Taken per tick
on a slow host (15,189 robot cycles in 12,120 ticks, 1.25 a tick), the mass read 265 g of the
stand-in's 300 g block. ``summary()`` gives the robot's cycles, the cycles its loop
missed and the ticks that found no new state.
"""

from __future__ import annotations

import math
import multiprocessing as mp
import queue
import sys
import time
from typing import Any

import numpy as np
from numpy.typing import NDArray

from mmtele.backends import franka_workers as fw
from mmtele.seam import (
    S_F1,
    S_F_WRIST,
    S_P,
    S_V,
    S_W,
    BackendError,
    RobotBackend,
    RobotCommand,
    RobotMeasurement,
)

_M_S = int(RobotMeasurement.SENSORS)
WAIT = 0.05
"""Seconds a tick waits for the robot's next state (a robot that has stopped answering is
not waited for longer: the tick goes on with the newest)."""


class FrankaError(BackendError):
    """The Franka robot could not be reached, or stopped (a reflex)."""


class FrankaRobot(RobotBackend):
    """The arm and its gripper at ``cfg.ip`` (a :class:`~mmtele.scenario.FrankaConfig`), in the
    robot side's frame anchored at ``start_position`` [m]."""

    takes_finger = True

    def __init__(self, cfg: Any, start_position: tuple[float, float, float], dt: float,
                 connect_timeout: float = 30.0) -> None:
        self.cfg, self.dt, self.timeout = cfg, dt, connect_timeout
        self.anchor = np.array(start_position, dtype=float)
        ctx = mp.get_context("spawn")  # a fork would copy the link's threads' locks
        self._ctx = ctx
        self.arm = fw.Slot(ctx.RawArray("d", fw.N_ARM))
        self.arm_cmd = fw.Slot(ctx.RawArray("d", fw.N_CMD))
        self.grip = fw.Slot(ctx.RawArray("d", fw.N_GRIP))
        self.grip_cmd = fw.Slot(ctx.RawArray("d", fw.N_GCMD))
        self.arm_cmd.view[fw.C_COUNT] = -1.0
        self.log: Any = ctx.Queue()
        self.procs: list[Any] = []
        self._a = np.zeros(fw.N_ARM)
        self._g = np.zeros(fw.N_GRIP)
        self.p0 = np.full(3, math.nan)
        self.writes = 0
        self.ticks = 0
        self.cycle = -1.0  # the robot cycle of the state read last
        self.cycle0 = -1.0  # and of the first state read
        self.no_new_state = 0
        self.width_missing = 0
        self.said: list[str] = []
        self.finger: Any = None  # a TopicSource, set by the robot side (takes_finger)
        self._f = math.nan  # its sample this tick [N]

    # ------------------------------------------------------------------ lifecycle
    def start(self) -> None:
        """Start the arm's and the gripper's processes and wait until both control (raises
        :class:`FrankaError`, in one line, if either cannot reach the robot)."""
        c = self.cfg
        arm_cfg = {"torque": list(c.collision_torque), "force": list(c.collision_force),
                   "impedance": [c.impedance[0]] * 3 + [c.impedance[1]] * 3,
                   "v_max": c.speed_max, "a_max": c.acceleration_max,
                   "stale_after": c.stale_after}
        grip_cfg = {"deadband": c.grip_deadband, "speed": c.grip_speed}
        realtime = c.realtime == "enforce"
        self.procs = [
            self._ctx.Process(target=fw.arm_main, name="mmtele-franka-arm", daemon=True,
                              args=(c.ip, realtime, arm_cfg, self.arm.arr, self.arm_cmd.arr,
                                    self.log)),
            self._ctx.Process(target=fw.gripper_main, name="mmtele-franka-gripper", daemon=True,
                              args=(c.ip, grip_cfg, self.grip.arr, self.grip_cmd.arr,
                                    self.log))]
        for p in self.procs:
            p.start()
        deadline = time.monotonic() + self.timeout
        while time.monotonic() < deadline:
            a, g = self.arm.read(self._a), self.grip.read(self._g)
            self._drain_log()
            if a[fw.A_STATUS] >= 2.0 or g[fw.G_STATUS] >= 2.0:
                self.stop()
                raise FrankaError(self.said[-1] if self.said else
                                  f"the Franka robot at {c.ip} did not start")
            if a[fw.A_STATUS] == 1.0 and g[fw.G_STATUS] == 1.0:
                self.p0 = a[fw.A_P0:fw.A_P0 + 3].copy()
                return
            time.sleep(0.01)
        self.stop()
        raise FrankaError(f"the Franka robot at {c.ip} did not answer within "
                          f"{self.timeout:.0f} s (is it on, and in FCI mode?)")

    def stop(self) -> None:
        """The arm to rest and the processes ended (also after an error)."""
        self.arm_cmd.write({fw.C_STOP: 1.0})
        self.grip_cmd.write({fw.GC_STOP: 1.0})
        for p in self.procs:
            p.join(timeout=5.0)
            if p.is_alive():
                p.terminate()
                p.join(timeout=2.0)
        self._drain_log()

    def _drain_log(self) -> None:
        while True:
            try:
                line = self.log.get_nowait()
            except (queue.Empty, OSError, ValueError):
                return
            self.said.append(line)
            print(f"mmtele robot: {line}", file=sys.stderr, flush=True)

    # ------------------------------------------------------------------ the seam
    def _to_w(self, p_o: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.asarray(p_o - self.p0 + self.anchor)

    def _next_state(self) -> NDArray[np.float64]:
        """The arm's state of a robot cycle newer than the last one read, waiting for it up to
        ``WAIT`` [s] (then the newest, counted as a tick without a new state)."""
        a = self.arm.read(self._a)
        deadline = time.perf_counter() + WAIT
        while a[fw.A_CYCLES] <= self.cycle and a[fw.A_STATUS] == 1.0:
            if time.perf_counter() > deadline:
                self.no_new_state += 1
                break
            time.sleep(5e-5)
            a = self.arm.read(self._a)
        self.cycle = a[fw.A_CYCLES]
        return a

    def read(self, k: int, meas: NDArray[np.float64]) -> None:
        """The newest state into ``meas`` (entries ``STAMP`` to ``F_GRIP``): that of the robot's
        next cycle, so that the side ticks on the robot's clock (a tick's samples are one robot
        cycle apart, whatever the robot's pace)."""
        a, g = self._next_state(), self.grip.read(self._g)
        m = RobotMeasurement
        if self.cycle0 < 0.0:
            self.cycle0 = self.cycle
        meas[m.STAMP] = (self.cycle - self.cycle0) * self.dt  # the robot's clock, a cycle a dt
        meas[m.P_EE:m.P_EE + 3] = self._to_w(a[fw.A_P:fw.A_P + 3])
        meas[m.V_EE:m.V_EE + 3] = a[fw.A_V:fw.A_V + 3]
        meas[m.W] = g[fw.G_WIDTH]
        meas[m.WDOT] = 0.0
        f = self._f = self.finger.sample() if self.finger is not None else math.nan
        meas[m.F_GRIP] = f if math.isfinite(f) else 0.0

    def write(self, k: int, cmd: NDArray[np.float64], meas: NDArray[np.float64]) -> None:
        """The command to the arm and the gripper; the tick's sensor samples into ``meas``."""
        c = RobotCommand
        self.writes += 1
        self.arm_cmd.write({fw.C_COUNT: float(self.writes),
                            fw.C_P: cmd[c.P:c.P + 3] - self.anchor + self.p0,
                            fw.C_V: cmd[c.V:c.V + 3]})
        self.grip_cmd.write({fw.GC_W: cmd[c.W], fw.GC_F: cmd[c.F_MAX]})
        a, g = self._a, self._g  # as read this tick
        y = meas[_M_S:]
        y[S_F1] = self._f  # the sample read with this tick's state
        moving = g[fw.G_MOVING] > 0.0
        y[S_W] = math.nan if moving else g[fw.G_WIDTH]
        self.width_missing += int(moving)
        y[S_P:S_P + 3] = self._to_w(a[fw.A_P:fw.A_P + 3])
        y[S_V:S_V + 3] = a[fw.A_V:fw.A_V + 3]
        y[S_F_WRIST:S_F_WRIST + 3] = -a[fw.A_F:fw.A_F + 3]
        self.ticks += 1
        if k % 500 == 0:
            self._drain_log()

    def record_truth(self, rec: NDArray[np.float64], r: int) -> None:
        """A real robot knows no truth: the truth columns stay NaN."""

    def summary(self) -> dict[str, Any]:
        a, g = self.arm.read(), self.grip.read()
        self._drain_log()
        return {"ip": self.cfg.ip, "arm": fw.STATUS.get(int(a[fw.A_STATUS]), "?"),
                "robot_cycles": int(a[fw.A_CYCLES]), "side_ticks": self.ticks,
                "ticks_without_a_new_state": self.no_new_state,
                "cycles_late": int(a[fw.A_LATE]), "cycles_command_stale": int(a[fw.A_STALE]),
                "gripper_motions": int(g[fw.G_MOTIONS]),
                "gripper_motions_failed": int(g[fw.G_FAILED]),
                "ticks_without_width": self.width_missing, "messages": list(self.said)}


__all__ = ["FrankaError", "FrankaRobot"]


def live_robot(sc: Any, robot: Any) -> FrankaRobot:
    """The registry's builder (:mod:`mmtele.backends.registry`): the scenario's Franka robot,
    started when the side runs (``robot``, the simulated bundle, is not used)."""
    return FrankaRobot(sc.robot.franka, sc.robot.start_position, sc.dt)
