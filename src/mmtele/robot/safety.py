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

**The grip while the operator feels nothing.** Each command carries the operator side's fade
gain (``CommandPacket.GAIN``). While it is 1 and the operator is heard, the link is healthy and
the commanded width is noted (``SAFE_W_HEALTHY``). While it is below 1 (the operator side's
parameters are late or lost, so its hand feels less than the object, or nothing) or the operator
is lost, the grip closes no further than that width less ``grip_margin``::

    w = max(w_cmd, w_healthy - grip_margin)     while gain < 1 or lost

A human hand closes when the force it pushed against vanishes; without this rule a flapping link
lets each fade squeeze the object a little more, until the finger reflex trips. Once the
operator feels the model in full again the grip follows it. The ticks the rule raised the width
are counted (``SAFE_GRIP_HELD``), with the most it raised it (``SAFE_GRIP_RAISED`` [m]).
``grip_rule`` 0 turns it off (a scripted operator, which does not react to the force).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit
from numpy.typing import NDArray

from mmtele.seam import S_F_WRIST, RobotMeasurement

SAFE_HEARD = 0  # when the last command was taken [s]; -inf: never
SAFE_LOST = 1  # 1 while the operator counts as lost
SAFE_REFLEX = 2  # 0: none; 1: the finger-force reflex; 2: the wrist-force reflex (latched)
SAFE_W = 3  # the width [m] at which the grasp force was last within its limit; NaN: none yet
SAFE_LIMITED = 4  # ticks on which the limiter changed the command
SAFE_STOPPED = 5  # ticks spent stopping or stopped (operator lost or reflex)
SAFE_REFLEX_T = 6  # when the reflex tripped [s, the robot side's clock]; NaN: never
SAFE_SINCE = 7  # ticks since the held command was taken
SAFE_W_HEALTHY = 8  # the commanded width [m] when the link was last healthy; NaN: never yet
SAFE_GRIP_HELD = 9  # ticks on which the grip rule raised the commanded width
SAFE_GRIP_RAISED = 10  # the most it raised it [m]
SAFE_N = 11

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
    grip_margin: float = 1e-3  # how far below the healthy width a faded grip may close [m]
    grip_rule: int = 1  # 1: hold the grip while the operator's force is faded; 0: follow


def safety_state() -> NDArray[np.float64]:
    """A fresh state: nothing heard, no reflex."""
    s = np.zeros(SAFE_N)
    s[SAFE_HEARD] = -math.inf
    s[SAFE_W] = math.nan
    s[SAFE_REFLEX_T] = math.nan
    s[SAFE_W_HEALTHY] = math.nan
    return s


@njit(cache=True)
def grip_guard(rp: ReflexParams, safe: NDArray[np.float64], w_cmd: float, gain: float) -> float:
    """The width [m] to command for ``w_cmd`` [m] when the operator side renders at ``gain``:
    noted while the link is healthy, held from closing further while it is not (see the
    module's docstring)."""
    if gain >= 1.0 and safe[SAFE_LOST] == 0.0:
        safe[SAFE_W_HEALTHY] = w_cmd
        return w_cmd
    floor = safe[SAFE_W_HEALTHY] - rp.grip_margin
    if rp.grip_rule == 0 or not math.isfinite(floor) or w_cmd >= floor:
        return w_cmd
    safe[SAFE_GRIP_HELD] += 1.0
    safe[SAFE_GRIP_RAISED] = max(safe[SAFE_GRIP_RAISED], floor - w_cmd)
    return floor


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


def safety_summary(safe: NDArray[np.float64]) -> dict[str, float | int | str]:
    """What the robot side's safety did, for a summary: the ticks the grip rule raised the width
    and the most it raised it [mm], the reflex that tripped (``none``), and the ticks the
    limiter changed the command or the side stopped."""
    return {"grip_held_ticks": int(safe[SAFE_GRIP_HELD]),
            "grip_raised_max_mm": float(1e3 * safe[SAFE_GRIP_RAISED]),
            "reflex": REFLEX_NAMES[int(safe[SAFE_REFLEX])],
            "limited_ticks": int(safe[SAFE_LIMITED]),
            "stopped_ticks": int(safe[SAFE_STOPPED])}
