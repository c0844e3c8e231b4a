"""The robot side's reference limiter: the target the controller follows never moves faster than
``v_max`` nor accelerates harder than ``a_max``, whatever the commands do; and the stop.

State: the reference position ``p`` [m] and its velocity ``u`` [m/s], shape (3,) each. Each tick
of length ``h`` [s] takes the newest command (position ``p_c`` [m], velocity ``v_c`` [m/s]):

**Follow.** The command is taken as it is when it is reachable within the limits::

    u_new = (p_c - p) / h
    if |u_new| <= v_max  and  |u_new - u| <= a_max h  and  |v_c| <= v_max:
        p = p_c,  u = u_new,  feed-forward v_c

so at 1 kHz a smooth command passes unchanged. Otherwise (a jump: a command after a gap, a
forged or faulty one) the reference approaches it on the braking curve, at most ``v_max``::

    e = p_c - p,   d = |e|
    u_des = v_c + e min(1/h, sqrt(2 a_max / d))        approach, able to stop in d
    u_des = u_des min(1, v_max / |u_des|)               |u| <= v_max
    u = u + clip_norm(u_des - u, a_max h)               |du/dt| <= a_max
    p = p + u h,   feed-forward u

**Stop** (the operator lost, or a reflex): the velocity goes to zero at ``a_stop``, and the
reference holds where it stopped::

    u = u - clip_norm(u, a_stop h),   p = p + u h

The reference travels at most ``|u|^2 / (2 a_stop) + |u| h`` after the stop begins
(:func:`stop_distance`).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit
from numpy.typing import NDArray

REF_P, REF_U = 0, 3  # the reference's position [m] and velocity [m/s] in its state (6,)


class LimiterParams(NamedTuple):
    """The reference's limits (SI units)."""

    v_max: float  # speed [m/s]
    a_max: float  # acceleration while following [m/s^2]
    a_stop: float  # deceleration of a stop [m/s^2]


def stop_distance(speed: float, a_stop: float, h: float) -> float:
    """The farthest [m] the reference travels once a stop begins at ``speed`` [m/s]."""
    return speed * speed / (2.0 * a_stop) + speed * h


@njit(cache=True, inline="always")
def _norm(x: float, y: float, z: float) -> float:
    return math.sqrt(x * x + y * y + z * z)


@njit(cache=True, inline="always")
def _step(dv_max: float, h: float, ref: NDArray[np.float64], dx: float, dy: float, dz: float,
          out_p: NDArray[np.float64], out_v: NDArray[np.float64]) -> None:
    n = _norm(dx, dy, dz)
    c = 1.0 if n <= dv_max else dv_max / n
    ref[REF_U] += dx * c  # |du| <= a h
    ref[REF_U + 1] += dy * c
    ref[REF_U + 2] += dz * c
    for i in range(3):
        ref[REF_P + i] += ref[REF_U + i] * h  # p = p + u h
        out_p[i] = ref[REF_P + i]
        out_v[i] = ref[REF_U + i]


@njit(cache=True)
def limiter_follow(lp: LimiterParams, h: float, ref: NDArray[np.float64],
                   p_c: NDArray[np.float64], v_c: NDArray[np.float64],
                   out_p: NDArray[np.float64], out_v: NDArray[np.float64]) -> bool:
    """One tick toward the command ``p_c``, ``v_c``; the limited target into ``out_p`` [m] and
    ``out_v`` [m/s]. True when the command passed unchanged."""
    ex = p_c[0] - ref[REF_P]
    ey = p_c[1] - ref[REF_P + 1]
    ez = p_c[2] - ref[REF_P + 2]
    ux, uy, uz = ex / h, ey / h, ez / h  # u_new = (p_c - p) / h
    if (_norm(ux, uy, uz) <= lp.v_max
            and _norm(ux - ref[REF_U], uy - ref[REF_U + 1], uz - ref[REF_U + 2]) <= lp.a_max * h
            and _norm(v_c[0], v_c[1], v_c[2]) <= lp.v_max):
        ref[REF_U], ref[REF_U + 1], ref[REF_U + 2] = ux, uy, uz
        for i in range(3):
            ref[REF_P + i] = p_c[i]
            out_p[i] = p_c[i]
            out_v[i] = v_c[i]
        return True
    d = _norm(ex, ey, ez)
    gain = 1.0 / h if d == 0.0 else min(1.0 / h, math.sqrt(2.0 * lp.a_max / d))
    ux = v_c[0] + ex * gain  # approach on the braking curve
    uy = v_c[1] + ey * gain
    uz = v_c[2] + ez * gain
    s = _norm(ux, uy, uz)
    c = 1.0 if s <= lp.v_max else lp.v_max / s  # |u_des| <= v_max
    _step(lp.a_max * h, h, ref, ux * c - ref[REF_U], uy * c - ref[REF_U + 1],
          uz * c - ref[REF_U + 2], out_p, out_v)
    return False


@njit(cache=True)
def limiter_stop(lp: LimiterParams, h: float, ref: NDArray[np.float64],
                 out_p: NDArray[np.float64], out_v: NDArray[np.float64]) -> None:
    """One tick of a stop: the velocity to zero at ``a_stop``, then hold."""
    _step(lp.a_stop * h, h, ref, -ref[REF_U], -ref[REF_U + 1], -ref[REF_U + 2], out_p, out_v)
