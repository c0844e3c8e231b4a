"""Streaming differentiation: the backward difference of a sampled signal.

::

    y[k] = (x[k] - x[k-1]) / h

with step ``h`` [s]. The thesis obtains acceleration by low-passing velocity, differentiating it,
and low-passing again (its Appendix C.2.2); the differentiator is the middle block of that chain.
Its phase lead is half a sample, ``h/2``, negligible against the filters' lag at 10 Hz.
"""

from __future__ import annotations

import numpy as np
from numba import njit
from numpy.typing import NDArray


@njit(cache=True)
def diff_bank_step(
    x_prev: NDArray[np.float64], x: NDArray[np.float64], h: float, y: NDArray[np.float64]
) -> None:
    """Backward difference of each channel into ``y``; updates ``x_prev`` in place."""
    for c in range(x.shape[0]):
        y[c] = (x[c] - x_prev[c]) / h  # y = (x[k] - x[k-1]) / h
        x_prev[c] = x[c]


class Differentiator:
    """Backward-difference differentiator for per-sample use from Python.

    Ports: input ``x`` shape (n_channels,) [u]; output ``dx/dt`` shape (n_channels,) [u/s].
    The first sample yields zero (the state starts on it).
    """

    def __init__(self, h: float, n_channels: int = 1) -> None:
        if h <= 0.0:
            raise ValueError(f"step h must be > 0 s, got {h}")
        self.h = h
        self.x_prev = np.zeros(n_channels)
        self._y = np.zeros(n_channels)
        self._started = False

    def step(self, x: NDArray[np.float64] | float) -> NDArray[np.float64]:
        """Differentiate one sample; returns a new array of shape (n_channels,)."""
        xv = np.broadcast_to(np.asarray(x, dtype=np.float64), self._y.shape).copy()
        if not self._started:
            self.x_prev[:] = xv
            self._started = True
        diff_bank_step(self.x_prev, xv, self.h, self._y)
        return self._y.copy()
