"""The seam where hardware plugs in: what a backend measures and what it is commanded.

A backend speaks only these four layouts, like Drake's hardware simulator, which speaks the
hardware's own messages: no controller, estimator or renderer lives in it. The simulated plant
(:mod:`mmtele.backends.plant`) and the simulated hand on a device
(:mod:`mmtele.backends.device`) are backends; a MuJoCo model, a Franka arm or an omega.7 is another
implementation of the same four rows.

**Robot backend.** Each tick the robot side reads the robot's state (:class:`RobotMeasurement`,
entries ``STAMP`` to ``F_GRIP``), writes a :class:`RobotCommand`, and then reads the sensor samples
the tick produced (entries ``F1`` on). The command carries the target, which a robot that closes
its own loop follows (a pose target with its velocity; a gripper width with a force limit, as
Franka's gripper takes), and what the robot side's controller
(:mod:`mmtele.robot.controller`) made of it: the Cartesian force of its impedance and the width
rate of its gripper servo, which a torque- or force-controlled robot applies. A backend reads the
entries its hardware takes.

**Device backend.** Each tick the operator side reads the device's state
(:class:`DeviceState`) and writes the forces to render on it (:class:`DeviceCommand`).

A backend in Python implements :class:`RobotBackend` or :class:`DeviceBackend`, and the general
path of :mod:`mmtele.simulation.general` runs the two sides against it; the simulated backends
also have compiled step functions, which the fused simulation loop calls directly.

All rows are float64 arrays in SI units, world frame ``W`` (z up).
"""

from __future__ import annotations

from enum import IntEnum
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

# the sensor channels, in bank order (entries SENSORS + S_* of a RobotMeasurement)
S_F1 = 0  # finger-1 normal force [N]
S_W = 1  # gripper width [m]
S_P = 2  # end-effector position [m], 3 entries
S_V = 5  # end-effector velocity [m/s], 3 entries
S_F_WRIST = 8  # wrist force, the hand's force on the object [N], 3 entries
N_SENSOR = 11
SENSOR_NAMES = (
    "finger_force", "grip_width", "ee_pose_x", "ee_pose_y", "ee_pose_z",
    "ee_twist_x", "ee_twist_y", "ee_twist_z", "wrist_wrench_x", "wrist_wrench_y",
    "wrist_wrench_z",
)


class RobotMeasurement(IntEnum):
    """What a robot backend measures, shape (N,)."""

    STAMP = 0  # time of the measurement [s]
    P_EE = 1  # the robot's own end-effector position (proprioception) [m], 3 entries
    V_EE = 4  # its velocity [m/s], 3 entries
    W = 7  # the gripper's width [m]
    WDOT = 8  # its rate [m/s]
    F_GRIP = 9  # the gripper's own grasp-force reading (mean finger force) [N]
    SENSORS = 10  # the sensor channels, N_SENSOR entries, S_F1 ... in bank order
    N = 10 + N_SENSOR


class RobotCommand(IntEnum):
    """What a robot backend is commanded, shape (N,)."""

    P = 0  # end-effector position target [m], 3 entries
    V = 3  # its velocity [m/s], 3 entries
    W = 6  # gripper width target [m]
    F_MAX = 7  # gripper force limit [N]
    F_CTRL = 8  # the robot side's Cartesian impedance force [N], 3 entries
    WDOT = 11  # the robot side's gripper servo rate [m/s]
    N = 12


class DeviceState(IntEnum):
    """What a device backend measures, shape (N,)."""

    STAMP = 0  # [s]
    P = 1  # handle position [m], 3 entries
    V = 4  # handle velocity [m/s], 3 entries
    A = 7  # handle acceleration [m/s^2], 3 entries (a scripted device knows it exactly)
    W = 10  # gripper opening, as a width [m]
    WDOT = 11  # its rate [m/s]
    N = 12


class DeviceCommand(IntEnum):
    """What a device backend is commanded, shape (N,)."""

    F_HAND = 0  # force on the handle [N], 3 entries
    F_FINGER = 3  # force on the gripper, positive opening [N]
    N = 4


N_RMEAS = int(RobotMeasurement.N)
N_RCMD = int(RobotCommand.N)
N_DSTATE = int(DeviceState.N)
N_DCMD = int(DeviceCommand.N)


class RobotBackend(Protocol):
    """A robot backend as the general path (:mod:`mmtele.simulation.general`) drives it; one
    tick is ``read``, the robot side's command, ``write``."""

    def read(self, k: int, meas: NDArray[np.float64]) -> None:
        """The robot's state at the start of tick ``k`` into ``meas`` (entries ``STAMP`` to
        ``F_GRIP`` of a RobotMeasurement row)."""

    def write(self, k: int, cmd: NDArray[np.float64], meas: NDArray[np.float64]) -> None:
        """Apply the RobotCommand ``cmd`` for tick ``k``; the tick's sensor samples into
        ``meas`` (entries ``SENSORS`` on)."""


class DeviceBackend(Protocol):
    """A device backend as the general path drives it: ``read``, the operator side, ``write``."""

    def read(self, k: int, state: NDArray[np.float64]) -> None:
        """The device's state at tick ``k`` into ``state`` (a DeviceState row)."""

    def write(self, k: int, force: NDArray[np.float64]) -> None:
        """Render the DeviceCommand ``force`` for tick ``k``."""
