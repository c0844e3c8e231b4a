"""The robot side's controller: a passive Cartesian impedance and the gripper servo.

Inputs: the target the robot side follows (position ``p_cmd_W`` [m] and velocity ``v_cmd_W``
[m/s], shape (3,); width ``w_cmd`` [m]) and the robot's own state from the backend's
:class:`~mmtele.seam.RobotMeasurement` (end-effector position and velocity, gripper
width, grasp force). Output: a :class:`~mmtele.seam.RobotCommand` row with the target and
the actuation.

**Cartesian impedance** (Hogan 1985), a spring-damper from the target to the end effector, passive
for any ``kp, kd >= 0``::

    f_ctrl_W = kp (p_cmd - p_ee) + kd (v_cmd - v_ee)

It is the Cartesian-space law of a Panda's impedance controller (franka_ros2's
``cartesian_impedance_example_controller``: ``tau = J^T (K e - D xdot)`` plus the model's
Coriolis and gravity terms, which a Cartesian body with its weight compensated does not need).

**Gripper servo** with a speed and a force limit, as Franka's gripper moves to a width::

    wdot = clip(k_w (w_cmd - w), -v_max, v_max),   and 0 while closing at f_grip >= f_max

with ``f_grip`` the gripper's grasp force (the mean finger force), so the gripper stalls at its
force limit instead of crushing the object.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit
from numpy.typing import NDArray

from mmtele.seam import RobotCommand, RobotMeasurement


class ControllerParams(NamedTuple):
    """Gains and limits of the robot side's controller (SI units)."""

    kp: float  # impedance stiffness [N/m]
    kd: float  # impedance damping [N s/m]
    grip_gain: float  # gripper servo gain k_w [1/s]
    grip_speed_max: float  # gripper width speed limit [m/s]
    grip_force_max: float  # gripper force limit (mean finger force) [N]


@njit(cache=True)
def controller_step(cp: ControllerParams, p_cmd_W: NDArray[np.float64],
                    v_cmd_W: NDArray[np.float64], w_cmd: float, meas: NDArray[np.float64],
                    cmd: NDArray[np.float64]) -> None:
    """Fill the command row ``cmd`` (RobotCommand) from the target and the robot's state in
    ``meas`` (RobotMeasurement)."""
    for i in range(3):
        cmd[RobotCommand.P + i] = p_cmd_W[i]
        cmd[RobotCommand.V + i] = v_cmd_W[i]
        cmd[RobotCommand.F_CTRL + i] = (
            cp.kp * (p_cmd_W[i] - meas[RobotMeasurement.P_EE + i])
            + cp.kd * (v_cmd_W[i] - meas[RobotMeasurement.V_EE + i]))  # kp e + kd de/dt
    cmd[RobotCommand.W] = w_cmd
    cmd[RobotCommand.F_MAX] = cp.grip_force_max
    wdot = cp.grip_gain * (w_cmd - meas[RobotMeasurement.W])  # k_w (w_cmd - w)
    if wdot > cp.grip_speed_max:
        wdot = cp.grip_speed_max
    elif wdot < -cp.grip_speed_max:
        wdot = -cp.grip_speed_max
    if wdot < 0.0 and meas[RobotMeasurement.F_GRIP] >= cp.grip_force_max:
        wdot = 0.0  # the gripper stalls at its force limit
    cmd[RobotCommand.WDOT] = wdot
