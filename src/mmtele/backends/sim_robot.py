"""The simulated robot as a backend: the plant and its sensors behind the seam's two calls.

A tick of a robot backend, as the robot side sees it (:mod:`mmtele.seam`):

1. :func:`sim_robot_read` puts the robot's own state (pose, velocity, width, grasp force) into
   the measurement row;
2. the robot side computes a command from it;
3. :func:`sim_robot_write` takes the command, steps the plant (:mod:`mmtele.physics.plant`) and
   samples the sensors (:mod:`mmtele.physics.sensors`) into the measurement's sensor entries.

Nothing here controls, filters or estimates. The true signals of the step (``truth``, layout
:class:`~mmtele.physics.plant.Truth`, and ``u``, what the sensors read) stay in the bundle for the
simulation's record: a real backend has no truth to give.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit
from numpy.typing import NDArray

from mmtele.physics.plant import PlantParams, Truth, X, plant_measure, plant_step
from mmtele.physics.sensors import Sensors, sensor_bank_step
from mmtele.seam import S_F1, S_F_WRIST, S_P, S_V, S_W, RobotBackend, RobotMeasurement


class SimRobot(NamedTuple):
    """The simulated robot: plant state and parameters, sensors, and the step's true signals."""

    x: NDArray[np.float64]  # plant state, layout X
    pp: PlantParams
    sensors: Sensors
    h: float  # step [s]
    truth: NDArray[np.float64]  # the last step's true signals, layout Truth
    u: NDArray[np.float64]  # what the sensors read in it, N_SENSOR entries


@njit(cache=True, inline="always")
def sim_robot_read(k: int, be: SimRobot, meas: NDArray[np.float64]) -> None:
    """The robot's state at the start of tick ``k`` into ``meas``."""
    plant_measure(be.x, be.pp, k * be.h, meas)


@njit(cache=True, inline="always")
def sim_robot_write(k: int, be: SimRobot, cmd: NDArray[np.float64],
                    meas: NDArray[np.float64]) -> None:
    """Apply ``cmd`` (RobotCommand) for tick ``k``: the plant steps, the sensors sample it into
    ``meas``'s sensor entries (position, velocity and width as at the start of the step)."""
    x, u, truth = be.x, be.u, be.truth
    u[S_W] = x[X.W]
    for i in range(3):
        u[S_P + i] = x[X.P_EE + i]
        u[S_V + i] = x[X.V_EE + i]
    plant_step(x, cmd, be.pp, be.h, truth)
    u[S_F1] = truth[Truth.F1]
    for i in range(3):
        u[S_F_WRIST + i] = truth[Truth.F_WRIST + i]
    s = be.sensors
    sensor_bank_step(k, u, s, s.noise[k % s.noise.shape[0]],
                     meas[RobotMeasurement.SENSORS:RobotMeasurement.SENSORS + u.shape[0]])


class SimRobotBackend(RobotBackend):
    """The simulated robot as a :class:`~mmtele.seam.RobotBackend`, for the general
    path."""

    def __init__(self, be: SimRobot) -> None:
        self.be = be

    def read(self, k: int, meas: NDArray[np.float64]) -> None:
        sim_robot_read(k, self.be, meas)

    def write(self, k: int, cmd: NDArray[np.float64], meas: NDArray[np.float64]) -> None:
        sim_robot_write(k, self.be, cmd, meas)
