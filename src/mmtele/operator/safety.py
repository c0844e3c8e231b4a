"""Operator-side safety and energy bookkeeping: the link-loss fade and the passivity observer.

**Fade.** The operator side renders from parameters that arrive over the network; when they stop
arriving it must not keep rendering a model it can no longer trust, nor cut the force at once (a
force step is itself a jolt). With ``age`` the time since the newest accepted parameter packet was
stamped, the rendering gain ``alpha`` moves toward 0 while ``age > timeout`` and toward 1 while
the link is healthy, at the rate ``1 / fade_time``, and the force is scaled by
``s(alpha) = 10 alpha^3 - 15 alpha^4 + 6 alpha^5``: a fade whose slope is zero at both ends, so
the force leaves and returns without a jump in it or in its rate.

**Passivity observer** (Hannaford & Ryu 2002). At a port with force ``f`` and velocity ``v`` the
energy that has flowed out of the port to the operator up to tick ``k`` is::

    E_obs[k] = sum_{j <= k} f[j] . v[j] h

A port that renders a passive environment can never deliver more energy than it was given, so
``E_obs`` bounded and not growing is the stability criterion the delay study uses.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray


@njit(cache=True)
def smooth_gain(alpha: float) -> float:
    """``s(alpha) = 10 a^3 - 15 a^4 + 6 a^5`` on [0, 1]: zero slope at both ends."""
    a = min(max(alpha, 0.0), 1.0)
    return a * a * a * (10.0 - 15.0 * a + 6.0 * a * a)


@njit(cache=True)
def fade_step(alpha: NDArray[np.float64], age: float, timeout: float, fade_time: float,
              h: float) -> float:
    """Advance the fade state ``alpha`` (shape (1,)) by one tick ``h`` [s] given the age [s] of
    the newest parameters (NaN or inf: none yet); returns the gain to apply to the forces."""
    healthy = math.isfinite(age) and age <= timeout
    rate = h / fade_time if fade_time > 0.0 else 1.0
    if healthy:
        alpha[0] = min(1.0, alpha[0] + rate)
    else:
        alpha[0] = max(0.0, alpha[0] - rate)
    return smooth_gain(alpha[0])


@njit(cache=True)
def po_step(energy: NDArray[np.float64], i: int, f: NDArray[np.float64],
            v: NDArray[np.float64], h: float) -> float:
    """Add one tick's ``f . v h`` [J] to ``energy[i]`` (the energy out of port ``i``); returns
    it."""
    p = 0.0
    for j in range(f.shape[0]):
        p += f[j] * v[j]
    energy[i] += p * h
    return energy[i]
