"""The robot side's own safety: it notices when its operator is lost, and its force reflexes.

State: one row ``safe`` (slots ``SAFE_*``) that the robot side's control carries.

**Operator lost.** The robot side notes when it last took a command (``SAFE_HEARD``, by its own
clock [s]); once commands came and then none for ``timeout`` [s] the operator counts as lost::

    lost = heard > -inf  and  now - heard > timeout

and the reference limiter (:mod:`mmtele.robot.limiter`) brakes to a stop and holds. A command
taken again ends it.

**Reflexes**, in the manner of a Franka arm's: past a finger-force limit (the gripper's own grasp
force reading ``F_GRIP``) or a wrist-force limit (the norm of the wrist sensor's newest sample)
the robot side latches a reflex for the rest of the run::

    reflex = F_GRIP > f_finger_max  or  |f_wrist| > f_wrist_max

It then stops as on operator loss and opens the gripper to ``SAFE_W``, the width at which the
grasp force was last within its limit, so no command can hold the object past the limit. A
non-finite reading is not a reading: it neither trips nor clears anything (the input gate of
:mod:`mmtele.robot.gate` counts it).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit
from numpy.typing import NDArray

from mmtele.backends.seam import S_F_WRIST, RobotMeasurement

SAFE_HEARD = 0  # when the last command was taken [s]; -inf: never
SAFE_LOST = 1  # 1 while the operator counts as lost
SAFE_REFLEX = 2  # 0: none; 1: the finger-force reflex; 2: the wrist-force reflex (latched)
SAFE_W = 3  # the width [m] at which the grasp force was last within its limit; NaN: none yet
SAFE_LIMITED = 4  # ticks on which the limiter changed the command
SAFE_STOPPED = 5  # ticks spent stopping or stopped (operator lost or reflex)
SAFE_REFLEX_T = 6  # when the reflex tripped [s, the robot side's clock]; NaN: never
SAFE_SINCE = 7  # ticks since the held command was taken
SAFE_N = 8

REFLEX_NAMES = ("none", "finger_force", "wrist_force")

_W = int(RobotMeasurement.W)
_F_GRIP = int(RobotMeasurement.F_GRIP)
_WRIST = int(RobotMeasurement.SENSORS) + S_F_WRIST


class ReflexParams(NamedTuple):
    """The robot side's force limits and how long it waits for commands (SI units)."""

    finger_max: float  # grasp force limit [N]
    wrist_max: float  # wrist force norm limit [N]
    width_max: float  # the gripper's opening [m]: where it opens to with no safe width known
    timeout: float  # without commands this long the operator counts as lost [s]


def safety_state() -> NDArray[np.float64]:
    """A fresh state: nothing heard, no reflex."""
    s = np.zeros(SAFE_N)
    s[SAFE_HEARD] = -math.inf
    s[SAFE_W] = math.nan
    s[SAFE_REFLEX_T] = math.nan
    return s


@njit(cache=True)
def operator_watch(rp: ReflexParams, safe: NDArray[np.float64], now: float) -> bool:
    """Whether the operator counts as lost at ``now`` [s]."""
    lost = safe[SAFE_HEARD] > -math.inf and now - safe[SAFE_HEARD] > rp.timeout
    safe[SAFE_LOST] = 1.0 if lost else 0.0
    return lost


@njit(cache=True)
def reflex_step(rp: ReflexParams, safe: NDArray[np.float64], meas: NDArray[np.float64],
                now: float) -> bool:
    """Check the newest forces in ``meas`` (RobotMeasurement); True while a reflex holds."""
    if safe[SAFE_REFLEX] != 0.0:
        return True
    f = meas[_F_GRIP]
    fx, fy, fz = meas[_WRIST], meas[_WRIST + 1], meas[_WRIST + 2]
    wrist = math.sqrt(fx * fx + fy * fy + fz * fz)
    if math.isfinite(f) and f > rp.finger_max:
        safe[SAFE_REFLEX] = 1.0
    elif math.isfinite(wrist) and wrist > rp.wrist_max:
        safe[SAFE_REFLEX] = 2.0
    elif math.isfinite(f) and math.isfinite(meas[_W]):
        safe[SAFE_W] = meas[_W]  # the grasp force is within its limit at this width
    if safe[SAFE_REFLEX] != 0.0:
        safe[SAFE_REFLEX_T] = now
        if not math.isfinite(safe[SAFE_W]):
            safe[SAFE_W] = rp.width_max
        return True
    return False
