"""The inertial sub-model: the load of the carried object felt at the wrist.

::

    F_W = m (a_W - g_W)

``F_W`` [N], shape (3,), is the force that the hand (gripper) applies to the object, expressed in
the world frame; ``m`` [kg] is the object's mass; ``a_W`` [m/s^2], shape (3,), its acceleration;
``g_W`` [m/s^2], shape (3,), gravity, ``(0, 0, -9.81)`` by default. At rest the hand holds the
weight up: ``F_W = (0, 0, m 9.81)``. This is the thesis's eq. (4), with the sign of ``g`` made
explicit. The reaction on the robot (what a joint-torque based external wrench reports) is
``-F_W``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

GRAVITY_W = np.array([0.0, 0.0, -9.81])
"""Gravity in the world frame [m/s^2], shape (3,): the package's one definition of ``g``, which the
plant, the estimators and the operator side's renderers each receive from the builder."""
GRAVITY_W.flags.writeable = False


def inertial_force(
    m: float, a_W: NDArray[np.float64], g_W: NDArray[np.float64] = GRAVITY_W
) -> NDArray[np.float64]:
    """Force [N], shape (3,) or (N, 3), that holds a mass ``m`` [kg] at acceleration ``a_W``."""
    return m * (np.asarray(a_W, dtype=float) - g_W)  # F = m (a - g)


def inertial_jacobian(
    a_W: NDArray[np.float64], g_W: NDArray[np.float64] = GRAVITY_W
) -> NDArray[np.float64]:
    """Derivative of :func:`inertial_force` with respect to ``m``: ``a - g`` [m/s^2]."""
    return np.asarray(a_W, dtype=float) - g_W
