"""The simulated robot backend's sensors: sampled, delayed, biased, noisy, quantised and
range-limited.

Each channel ``c`` of a sensor bank reads a true signal ``u_c`` and outputs::

    y_c[k] = sat( q( u_c[k - L_c] + b_c + sigma_c n_c[k] ) )   on its sample ticks,
    y_c[k] = y_c[k-1]                                          between them (zero-order hold)

with latency ``L_c`` [ticks], bias ``b_c``, white Gaussian noise of standard deviation
``sigma_c`` (``n_c`` is drawn from the scenario's seeded generator before the run, so a run is
reproducible to the bit), quantisation ``q`` to the resolution ``r_c`` and saturation ``sat`` to
the range ``[lo_c, hi_c]``. A sample tick is one where ``k`` is a multiple of the decimation
``D_c = base_rate / rate_c``. Samples that hit the range are counted per channel.

The robot side's sensors and their defaults (each stated with its source in ``scenarios/``):
finger-1 normal force, gripper width, end-effector position and velocity, wrist force.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit
from numpy.typing import NDArray


class Sensors(NamedTuple):
    """A bank's description (per channel, shape (n_ch,)) and run-time state, as the compiled
    loops take it."""

    hist: NDArray[np.float64]  # (L, n_ch) latency ring
    decim: NDArray[np.int64]  # ticks between samples
    latency: NDArray[np.int64]  # [ticks]
    sigma: NDArray[np.float64]  # noise standard deviation, in the channel's unit
    bias: NDArray[np.float64]
    resolution: NDArray[np.float64]
    lo: NDArray[np.float64]  # range
    hi: NDArray[np.float64]
    noise: NDArray[np.float64]  # (N, n_ch) unit normal draws, used cyclically
    held: NDArray[np.float64]  # zero-order hold
    saturated: NDArray[np.int64]  # samples that hit the range


@njit(cache=True)
def sensor_bank_step(k: int, u: NDArray[np.float64], s: Sensors, noise: NDArray[np.float64],
                     y: NDArray[np.float64]) -> None:
    """Sample the true signals ``u`` (n_ch,) at tick ``k`` into the measured ``y`` (n_ch,), with
    this tick's unit normal draws ``noise`` (n_ch,)."""
    hist, decim, latency, sigma, bias = s.hist, s.decim, s.latency, s.sigma, s.bias
    resolution, lo, hi, held, saturated = s.resolution, s.lo, s.hi, s.held, s.saturated
    L = hist.shape[0]
    if k == 0:
        for r in range(L):
            for c in range(u.shape[0]):
                hist[r, c] = u[c]
    row = k % L
    for c in range(u.shape[0]):
        hist[row, c] = u[c]
    for c in range(u.shape[0]):
        if k % decim[c] == 0:
            v = hist[(k - latency[c]) % L, c] + bias[c] + sigma[c] * noise[c]
            if resolution[c] > 0.0:
                v = np.round(v / resolution[c]) * resolution[c]
            if v < lo[c]:
                v = lo[c]
                saturated[c] += 1
            elif v > hi[c]:
                v = hi[c]
                saturated[c] += 1
            held[c] = v
        y[c] = held[c]


