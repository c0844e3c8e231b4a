"""The seam where hardware plugs in: what a backend measures and what it is commanded.

A backend speaks only these four layouts, like Drake's hardware simulator, which speaks the
hardware's own messages: no controller, estimator or renderer lives in it. The simulated robot
(:mod:`mmtele.backends.sim_robot`, over :mod:`mmtele.physics.plant`) and the simulated hand on a
device (:mod:`mmtele.backends.sim_device`) are backends; a MuJoCo model, a Franka arm or an
omega.7 is another implementation of the same four rows.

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

A backend in Python is a :class:`RobotBackend` or a :class:`DeviceBackend` (their lifecycle:
``start``, ``read``, ``write``, ``stop``, and the error path, :class:`BackendError`), chosen by
name in :mod:`mmtele.backends.registry`, and the general
path of :mod:`mmtele.simulation.general` runs the two sides against it; the simulated backends
also have compiled step functions, which the fused simulation loop calls directly.

All rows are float64 arrays in SI units, world frame ``W`` (z up).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from enum import IntEnum
from typing import Any

import numpy as np
from numpy.typing import NDArray

from mmtele.errors import MmteleError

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


class BackendError(MmteleError):
    """A backend's fault, in one line (a robot that refused to start, a device that stopped
    answering). A side meets it the same way for every backend: the side stops, the backend's
    :meth:`~RobotBackend.stop` brings it to rest, and the command ends with that line."""


class RobotBackend(ABC):
    """A robot backend's lifecycle, as ros2_control's hardware interface has one: made from the
    scenario (its registry row's ``live`` function, :mod:`mmtele.backends.registry`), then
    :meth:`start` before the side's clock starts, :meth:`read` and :meth:`write` each tick, and
    :meth:`stop` after the last one, also after an error. Each step raises
    :class:`BackendError` for a fault. What a backend may add is declared here, with what it
    does when it has nothing to add."""

    takes_finger: bool = False
    """True if the backend reads a finger-force source itself (``finger``, set before
    :meth:`start`); otherwise the side puts the source's sample into the measurement."""
    finger: Any = None

    def start(self) -> None:  # noqa: B027 -- an optional step, a no-op unless a backend needs it
        """Connect and bring the robot to where the run starts (no-op if nothing to do)."""

    @abstractmethod
    def read(self, k: int, meas: NDArray[np.float64]) -> None:
        """The robot's state at the start of tick ``k`` into ``meas`` (entries ``STAMP`` to
        ``F_GRIP`` of a RobotMeasurement row)."""

    @abstractmethod
    def write(self, k: int, cmd: NDArray[np.float64], meas: NDArray[np.float64]) -> None:
        """Apply the RobotCommand ``cmd`` for tick ``k``; the tick's sensor samples into
        ``meas`` (entries ``SENSORS`` on)."""

    def stop(self) -> None:  # noqa: B027 -- an optional step, a no-op unless a backend needs it
        """Bring the robot to rest and let it go (no-op if nothing to do); called once, also
        after an error."""

    def record_truth(self, rec: NDArray[np.float64], r: int) -> None:  # noqa: B027 -- an optional step, a no-op unless a backend needs it
        """Write what the backend knows to be true into the record's row ``r`` (a simulated
        engine's object); hardware knows nothing, and leaves the row's NaN."""

    def summary(self) -> dict[str, Any]:
        """The backend's own counters for the side's summary (empty if none)."""
        return {}


class DeviceBackend(ABC):
    """A device backend's lifecycle: made from the scenario, :meth:`start` (forces on),
    :meth:`read` and :meth:`write` each tick, :meth:`stop` (zero force, forces off), also after
    an error; a fault is a :class:`BackendError`."""

    def start(self) -> None:  # noqa: B027 -- an optional step, a no-op unless a backend needs it
        """Open the device and turn its forces on (no-op if nothing to do)."""

    @abstractmethod
    def read(self, k: int, state: NDArray[np.float64]) -> None:
        """The device's state at tick ``k`` into ``state`` (a DeviceState row)."""

    @abstractmethod
    def write(self, k: int, force: NDArray[np.float64]) -> None:
        """Render the DeviceCommand ``force`` for tick ``k``."""

    def stop(self) -> None:  # noqa: B027 -- an optional step, a no-op unless a backend needs it
        """Zero the force and close the device (no-op if nothing to do); called once, also
        after an error."""

    def summary(self) -> dict[str, Any]:
        """The backend's own counters for the side's summary (empty if none)."""
        return {}
