"""The parameter packets' send policy: a packet period, and a perceptual deadband with keep-alive.

A parameter packet is due on every ``period``-th tick. With a deadband (Hinterseer, Hirche,
Chaudhuri, Steinbach & Buss 2008) a due packet is sent only when some parameter has changed by more
than the Weber fraction ``deadband`` of its value at the last packet sent, or ``keepalive`` ticks
have passed since it (so the receiver can tell a quiet link from a dead one)::

    send  <=>  k mod period = 0
               and ( k - k_last >= keepalive  or  max_i |v_i - v_i,last| > d |v_i,last| )

The simulation's robot side and a live robot side call the same :func:`param_send_due`, so both send
the same packets with the same sequence numbers.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit
from numpy.typing import NDArray

N_WATCHED = 5
"""The parameters the deadband watches: K, B, n, m (first axis), w0."""


class SendPolicy(NamedTuple):
    period: int  # ticks between due packets
    deadband: float  # Weber fraction (0: off)
    keepalive: int  # with the deadband, a packet at least this often [ticks]


class SendState(NamedTuple):
    last: NDArray[np.float64]  # (N_WATCHED,) the watched values as last sent
    tick: NDArray[np.int64]  # (1,) when the last packet went out
    seq: NDArray[np.int64]  # (1,) the last packet's sequence number (0: none yet)


def send_state() -> SendState:
    """Nothing sent yet."""
    return SendState(np.full(N_WATCHED, np.nan), np.array([-(10**9)], np.int64),
                     np.zeros(1, np.int64))


@njit(cache=True)
def deadband_should_send(now: NDArray[np.float64], last: NDArray[np.float64], k: int,
                         last_tick: int, weber: float, keepalive: int) -> bool:
    """True when any entry of ``now`` differs from ``last`` (the last values sent) by more
    than the Weber fraction ``weber`` of ``|last|``, or ``keepalive`` ticks have passed."""
    if k - last_tick >= keepalive:
        return True
    for i in range(now.shape[0]):
        ref = abs(last[i])
        if not math.isfinite(now[i]) or not math.isfinite(last[i]):
            if not (math.isnan(now[i]) and math.isnan(last[i])):
                return True
            continue
        if abs(now[i] - last[i]) > weber * ref:  # |v - v_last| > d |v_last|
            return True
    return False


@njit(cache=True)
def param_send_due(k: int, pol: SendPolicy, st: SendState, now: NDArray[np.float64]) -> bool:
    """Whether a parameter packet goes out at tick ``k`` with the watched values ``now``
    (N_WATCHED,); if so the state records it and ``st.seq[0]`` is its sequence number."""
    if k % pol.period != 0:
        return False
    if pol.deadband > 0.0:
        if not deadband_should_send(now, st.last, k, st.tick[0], pol.deadband, pol.keepalive):
            return False
        for i in range(now.shape[0]):
            st.last[i] = now[i]
        st.tick[0] = k
    st.seq[0] += 1
    return True
