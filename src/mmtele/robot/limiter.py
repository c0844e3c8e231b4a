"""The robot side's reference limiter: the target the controller follows never moves faster than
``v_max`` nor accelerates harder than ``a_max``, whatever the commands do; and the stop.

State (``REF_N``,): the reference position ``p`` [m] and its velocity ``u`` [m/s], shape (3,)
each, and whether the filter or a stop has it. Each tick of length ``h`` [s] takes the newest
command (position ``p_c`` [m], velocity ``v_c`` [m/s]):

**Follow.** The command is taken as it is when it is reachable within the limits::

    u_new = (p_c - p) / h
    if |u_new| <= v_max  and  |u_new - u| <= a_max h  and  |v_c| <= v_max:
        p = p_c,  u = u_new,  feed-forward v_c

so at 1 kHz a smooth command passes unchanged. The step that lands on the command after the
filter or a stop leaves the reference at the command's own velocity, ``u = v_c``: the landing
step's velocity would be one more step for the next tick to undo.

Otherwise (a jump: a command after a gap, a jittered one, a faulty one, or frames that arrive
a tick early or late on a real link) the reference follows it through a critically damped
second-order filter of natural frequency ``omega`` with the command's velocity as feed-forward,
saturated::

    a_des = omega^2 (p_c - p) + 2 omega (v_c - u)
    u = u + clip_norm(a_des h, a_max h)                 |du/dt| <= a_max
    u = u min(1, v_max / |u|)                           |u| <= v_max
    p = p + u h,   feed-forward u

Unsaturated it is linear and does not overshoot a step; saturated it moves at the limits. On a
loopback link, where frames arrive a tick early or late, the filter has the reference most of
the time: on the ``live`` scenario's 0.5 Hz circles the reference is then 1.4 mm RMS from the
operator's scripted intent, against 0.4 mm (the hand's own following error) when every command
passes.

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

REF_P, REF_U, REF_FILTERING = 0, 3, 6  # the reference's position [m], velocity [m/s], and 1 while
# the filter (or a stop) has it
REF_N = 7


class LimiterParams(NamedTuple):
    """The reference's limits (SI units)."""

    v_max: float  # speed [m/s]
    a_max: float  # acceleration while following [m/s^2]
    a_stop: float  # deceleration of a stop [m/s^2]
    omega: float = 2.0 * math.pi * 3.0  # the filter's natural frequency [rad/s]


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
        if ref[REF_FILTERING] != 0.0:  # landing from the filter: go on at the command's velocity
            ux, uy, uz = v_c[0], v_c[1], v_c[2]  # (its own step would be one more step to undo)
        ref[REF_U], ref[REF_U + 1], ref[REF_U + 2] = ux, uy, uz
        ref[REF_FILTERING] = 0.0
        for i in range(3):
            ref[REF_P + i] = p_c[i]
            out_p[i] = p_c[i]
            out_v[i] = v_c[i]
        return True
    w2, w1 = lp.omega * lp.omega, 2.0 * lp.omega
    ax = w2 * ex + w1 * (v_c[0] - ref[REF_U])  # a_des = omega^2 e + 2 omega (v_c - u)
    ay = w2 * ey + w1 * (v_c[1] - ref[REF_U + 1])
    az = w2 * ez + w1 * (v_c[2] - ref[REF_U + 2])
    n = _norm(ax, ay, az) * h
    c = 1.0 if n <= lp.a_max * h else lp.a_max * h / n  # |du| <= a_max h
    ux = ref[REF_U] + ax * h * c
    uy = ref[REF_U + 1] + ay * h * c
    uz = ref[REF_U + 2] + az * h * c
    s = _norm(ux, uy, uz)
    k = 1.0 if s <= lp.v_max else lp.v_max / s  # |u| <= v_max
    _step(math.inf, h, ref, ux * k - ref[REF_U], uy * k - ref[REF_U + 1],
          uz * k - ref[REF_U + 2], out_p, out_v)
    ref[REF_FILTERING] = 1.0
    return False


@njit(cache=True)
def limiter_stop(lp: LimiterParams, h: float, ref: NDArray[np.float64],
                 out_p: NDArray[np.float64], out_v: NDArray[np.float64]) -> None:
    """One tick of a stop: the velocity to zero at ``a_stop``, then hold."""
    _step(lp.a_stop * h, h, ref, -ref[REF_U], -ref[REF_U + 1], -ref[REF_U + 2], out_p, out_v)
    ref[REF_FILTERING] = 1.0
