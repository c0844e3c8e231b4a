"""Sensors of the robot side: sampled, delayed, biased, noisy, quantised and range-limited.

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

from dataclasses import dataclass

import numpy as np
from numba import njit
from numpy.typing import NDArray


@njit(cache=True)
def sensor_bank_step(
    k: int,
    u: NDArray[np.float64],
    hist: NDArray[np.float64],
    decim: NDArray[np.int64],
    latency: NDArray[np.int64],
    sigma: NDArray[np.float64],
    bias: NDArray[np.float64],
    resolution: NDArray[np.float64],
    lo: NDArray[np.float64],
    hi: NDArray[np.float64],
    noise: NDArray[np.float64],
    held: NDArray[np.float64],
    saturated: NDArray[np.int64],
    y: NDArray[np.float64],
) -> None:
    """Sample the true signals ``u`` (n_ch,) at tick ``k`` into the measured ``y`` (n_ch,).

    ``hist`` (L, n_ch) is the latency ring buffer, ``held`` (n_ch,) the zero-order hold, and
    ``noise`` (n_ch,) this tick's unit normal draws.
    """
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


@dataclass
class SensorBank:
    """Arrays describing a bank of sensor channels, and their run-time state.

    Ports: input the true signals, shape (n_ch,); output the measured signals, shape (n_ch,), in
    the same units.
    """

    names: tuple[str, ...]
    decim: NDArray[np.int64]
    latency: NDArray[np.int64]
    sigma: NDArray[np.float64]
    bias: NDArray[np.float64]
    resolution: NDArray[np.float64]
    lo: NDArray[np.float64]
    hi: NDArray[np.float64]

    def __post_init__(self) -> None:
        n = len(self.names)
        self.hist = np.zeros((int(self.latency.max()) + 1, n))
        self.held = np.zeros(n)
        self.saturated = np.zeros(n, dtype=np.int64)

    @property
    def n_channels(self) -> int:
        return len(self.names)

    def step(
        self, k: int, u: NDArray[np.float64], noise: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        """Measure the true signals ``u`` at tick ``k`` with this tick's unit draws ``noise``."""
        y = np.empty(self.n_channels)
        sensor_bank_step(
            k, np.asarray(u, float), self.hist, self.decim, self.latency, self.sigma,
            self.bias, self.resolution, self.lo, self.hi, np.asarray(noise, float),
            self.held, self.saturated, y,
        )
        return y
