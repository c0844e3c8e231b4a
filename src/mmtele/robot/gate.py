"""The robot side's input gate: a measurement that is NaN, infinite or out of its sensor's range
never reaches the filters.

Per channel ``c`` of a tick's measurement ``y`` (N_SENSOR,)::

    clean_c = y_c           if y_c is finite and lo_c <= y_c <= hi_c
    clean_c = last_good_c   otherwise (the sample is counted in rejected_c)

Until a channel has delivered one good sample its clean value is NaN, and the robot side's
processing waits (:mod:`mmtele.robot.processing`).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit
from numpy.typing import NDArray

from mmtele.seam import N_SENSOR

REJECT_NAN, REJECT_INF, REJECT_RANGE = 0, 1, 2  # the kinds of bad sample a gate counts
N_REJECT = 3
REJECT_KINDS = ("nan", "infinite", "out_of_range")


class InputGate(NamedTuple):
    """Validity limits of each measured channel and the gate's state."""

    lo: NDArray[np.float64]  # (N_SENSOR,) lowest valid value, the sensor's range
    hi: NDArray[np.float64]  # (N_SENSOR,) highest valid value
    last_good: NDArray[np.float64]  # (N_SENSOR,) NaN until the channel's first good sample
    rejected: NDArray[np.int64]  # (N_SENSOR, 3) bad samples per channel, by kind (REJECT_*)
    started: NDArray[np.int64]  # (1,) 1 once the filters run


def input_gate(lo: NDArray[np.float64], hi: NDArray[np.float64]) -> InputGate:
    """A fresh gate for channels with valid ranges ``[lo, hi]``, each shape (N_SENSOR,)."""
    return InputGate(lo=np.asarray(lo, float).copy(), hi=np.asarray(hi, float).copy(),
                     last_good=np.full(N_SENSOR, np.nan),
                     rejected=np.zeros((N_SENSOR, N_REJECT), np.int64),
                     started=np.zeros(1, np.int64))


@njit(cache=True)
def gate_step(gate: InputGate, y: NDArray[np.float64], clean: NDArray[np.float64]) -> bool:
    """Gate this tick's measurement ``y`` into ``clean``; True when every channel has a good
    value."""
    lo, hi, last_good, rejected = gate.lo, gate.hi, gate.last_good, gate.rejected
    have_all = True
    for c in range(N_SENSOR):
        v = y[c]
        if math.isfinite(v) and lo[c] <= v <= hi[c]:
            last_good[c] = v
        elif math.isnan(v):
            rejected[c, REJECT_NAN] += 1
        elif math.isinf(v):
            rejected[c, REJECT_INF] += 1
        else:
            rejected[c, REJECT_RANGE] += 1
        clean[c] = last_good[c]  # hold the last good value
        if not math.isfinite(clean[c]):
            have_all = False
    return have_all
