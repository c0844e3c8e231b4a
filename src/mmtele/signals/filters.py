"""Streaming low-pass filters of any order, designed with ``scipy.signal``.

A Butterworth low-pass of order ``N`` and cut-off ``f_c`` is designed once with
``scipy.signal.butter(N, f_c, fs=rate_hz, output="sos")`` and then run one sample at a time over a
bank of channels, in transposed direct form II per second-order section, exactly the recursion of
``scipy.signal.sosfilt``::

    y    = b0 x + z0
    z0 <- b1 x - a1 y + z1
    z1 <- b2 x - a2 y

State ``z`` has shape (n_channels, n_sections, 2). ``sosfilt`` itself is a batch call: it cannot be
fed a sample per tick from inside the compiled simulation loop or a 1 kHz control loop without
paying its call overhead per sample (about 10 us), so the recursion is written here by hand and
tested against ``sosfilt`` to 1e-12 on the same samples (``tests/test_signals.py``).
"""

from __future__ import annotations

import numpy as np
from numba import njit
from numpy.typing import NDArray
from scipy import signal

from mmtele.errors import ScenarioError


def design_lowpass(cutoff_hz: float, rate_hz: float, order: int = 2) -> NDArray[np.float64]:
    """Butterworth low-pass as second-order sections, shape (ceil(order/2), 6).

    Raises :class:`ScenarioError` if the cut-off is not below the Nyquist frequency.
    """
    if order < 1:
        raise ScenarioError(f"filter order must be >= 1, got {order}")
    if not 0.0 < cutoff_hz < 0.5 * rate_hz:
        raise ScenarioError(
            f"filter cut-off {cutoff_hz} Hz must lie in (0, {0.5 * rate_hz}) Hz "
            f"(below Nyquist at {rate_hz} Hz)"
        )
    sos: NDArray[np.float64] = signal.butter(order, cutoff_hz, fs=rate_hz, output="sos")
    return np.ascontiguousarray(sos, dtype=np.float64)


def sos_bank_init(
    sos: NDArray[np.float64], x0: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Filter state, shape (n_channels, n_sections, 2), at rest on the constant inputs ``x0``.

    Starting at rest on the first sample avoids the start-up transient of a zero state.
    """
    zi = signal.sosfilt_zi(sos)  # steady state for a unit step, shape (n_sections, 2)
    x0 = np.atleast_1d(np.asarray(x0, dtype=np.float64))
    return np.ascontiguousarray(zi[None, :, :] * x0[:, None, None])


@njit(cache=True)
def sos_bank_step(
    sos: NDArray[np.float64],
    z: NDArray[np.float64],
    x: NDArray[np.float64],
    y: NDArray[np.float64],
) -> None:
    """Advance every channel one sample: input ``x`` (n_channels,), output into ``y``."""
    n_ch = x.shape[0]
    n_sec = sos.shape[0]
    for c in range(n_ch):
        v = x[c]
        for s in range(n_sec):
            b0 = sos[s, 0]
            b1 = sos[s, 1]
            b2 = sos[s, 2]
            a1 = sos[s, 4]
            a2 = sos[s, 5]
            out = b0 * v + z[c, s, 0]  # y = b0 x + z0
            z[c, s, 0] = b1 * v - a1 * out + z[c, s, 1]
            z[c, s, 1] = b2 * v - a2 * out
            v = out
        y[c] = v


