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


