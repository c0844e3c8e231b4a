"""A realistic network link, one direction per instance: delay that varies and jitters, loss
(independent or bursty), duplication, reordering, and a bandwidth cap.

Each packet sent at tick ``k`` is, in order:

0. **lost** if sent during the configured outage;
1. **lost** with probability ``loss`` (independent, Bernoulli) or, when ``burst_p_gb > 0``, by a
   Gilbert-Elliott channel (Gilbert 1960; Elliott 1963): a two-state Markov chain, good to bad
   with probability ``burst_p_gb`` per packet and back with ``burst_p_bg``, losing packets with
   probability ``loss`` in the good state and ``burst_loss`` in the bad one;
2. **queued** behind the bandwidth cap: the link serialises at most ``rate`` packets per tick, so a
   packet waits for the ones before it (a leaky bucket); a packet that would wait longer than
   ``queue_ticks`` is dropped as an overflow;
3. **delayed** by ``delay + vary sin(2 pi k / vary_period) + jitter n`` ticks (``n`` standard
   normal), never less than zero: jitter larger than the packet spacing reorders packets, as a
   real network does;
4. **duplicated** with probability ``duplicate``, the copy with its own jitter.

The random draws come from arrays the builder fills from the scenario's seeded generator, so a
run is reproducible to the bit and the same with or without compilation.

What the receiving side takes of what arrives is :mod:`mmtele.channel.receiver`'s rule, and what
the robot side sends is :mod:`mmtele.channel.policy`'s; this module is the network alone.

The in-flight packets sit in a fixed pool of slots scanned linearly: with at most a few thousand
packets in flight (1 kHz for 2 s) the scan costs about a microsecond, and it needs no
allocation inside the compiled loop.
"""

from __future__ import annotations

import math
from enum import IntEnum
from typing import NamedTuple

import numpy as np
from numba import njit
from numpy.typing import NDArray


class LinkParams(NamedTuple):
    """One direction of the link, in ticks and probabilities."""

    delay: float  # base one-way delay [ticks]
    vary: float  # amplitude of a slow sinusoidal variation of the delay [ticks]
    vary_period: float  # its period [ticks]
    jitter: float  # standard deviation of the per-packet jitter [ticks]
    loss: float  # loss probability (the good state's, with bursts)
    burst_p_gb: float  # Gilbert-Elliott: good -> bad per packet (0: independent loss)
    burst_p_bg: float  # bad -> good per packet
    burst_loss: float  # loss probability in the bad state
    duplicate: float  # duplication probability
    rate: float  # packets per tick the link can carry (inf: no cap)
    queue_ticks: float  # longest wait behind the cap before a packet is dropped
    outage_start: float = -1.0  # an outage: every packet sent in [start, end) is lost [ticks]
    outage_end: float = -1.0


class Draw(IntEnum):
    """Columns of a link's random draws, one row per packet sent."""

    LOSS = 0  # uniform
    STATE = 1  # uniform, for the Gilbert-Elliott transition
    JITTER = 2  # standard normal
    DUP = 3  # uniform
    DUP_JITTER = 4  # standard normal
    N = 5


class LinkStat(IntEnum):
    """Entries of a link's state and counters (int64)."""

    SENT = 0
    LOST = 1
    DUPLICATED = 2
    OVERFLOW = 3
    DELIVERED = 4
    BAD_STATE = 5  # 1 while the Gilbert-Elliott chain is in its bad state
    DRAW = 6  # next row of the draws
    ORDER = 7  # insertion counter, to keep ties in send order
    OUTAGE = 8  # packets lost to an outage
    N = 9


N_DRAW = int(Draw.N)
N_LINKSTAT = int(LinkStat.N)


class LinkState(NamedTuple):
    due: NDArray[np.int64]  # (capacity,) delivery tick of each slot, -1 when free
    order: NDArray[np.int64]  # (capacity,) insertion order of each slot
    payload: NDArray[np.float64]  # (capacity, n_fields)
    stat: NDArray[np.int64]  # (N_LINKSTAT,)
    busy_until: NDArray[np.float64]  # (1,) when the bandwidth-capped sender is free [ticks]
    draws: NDArray[np.float64]  # (n_packets_max, N_DRAW)


def link_state(capacity: int, n_fields: int, draws: NDArray[np.float64]) -> LinkState:
    """An empty link with ``capacity`` slots for packets in flight."""
    return LinkState(due=np.full(capacity, -1, np.int64), order=np.zeros(capacity, np.int64),
                     payload=np.zeros((capacity, n_fields)), stat=np.zeros(N_LINKSTAT, np.int64),
                     busy_until=np.zeros(1), draws=np.ascontiguousarray(draws))


def link_draws(rng: np.random.Generator, n: int) -> NDArray[np.float64]:
    """The random draws for ``n`` packets, from a seeded generator."""
    d = np.empty((n, N_DRAW))
    d[:, Draw.LOSS] = rng.random(n)
    d[:, Draw.STATE] = rng.random(n)
    d[:, Draw.JITTER] = rng.standard_normal(n)
    d[:, Draw.DUP] = rng.random(n)
    d[:, Draw.DUP_JITTER] = rng.standard_normal(n)
    return d


@njit(cache=True)
def _insert(st: LinkState, due: int, row: NDArray[np.float64]) -> bool:
    for i in range(st.due.shape[0]):
        if st.due[i] < 0:
            st.due[i] = due
            st.order[i] = st.stat[LinkStat.ORDER]
            st.stat[LinkStat.ORDER] += 1
            for j in range(row.shape[0]):
                st.payload[i, j] = row[j]
            return True
    st.stat[LinkStat.OVERFLOW] += 1
    return False


@njit(cache=True)
def link_send(k: int, row: NDArray[np.float64], p: LinkParams, st: LinkState) -> bool:
    """Send ``row`` at tick ``k``; returns whether it entered the network (not lost, not
    dropped at the cap)."""
    st.stat[LinkStat.SENT] += 1
    if p.outage_start <= k < p.outage_end:
        st.stat[LinkStat.OUTAGE] += 1
        return False
    r = st.stat[LinkStat.DRAW]
    st.stat[LinkStat.DRAW] = (r + 1) % st.draws.shape[0]
    d = st.draws[r]
    # 1. loss, with the Gilbert-Elliott state stepped once per packet
    if p.burst_p_gb > 0.0:
        if st.stat[LinkStat.BAD_STATE] == 0:
            if d[Draw.STATE] < p.burst_p_gb:
                st.stat[LinkStat.BAD_STATE] = 1
        elif d[Draw.STATE] < p.burst_p_bg:
            st.stat[LinkStat.BAD_STATE] = 0
        p_loss = p.burst_loss if st.stat[LinkStat.BAD_STATE] == 1 else p.loss
    else:
        p_loss = p.loss
    if d[Draw.LOSS] < p_loss:
        st.stat[LinkStat.LOST] += 1
        return False
    # 2. the bandwidth cap: wait for the packets ahead
    wait = 0.0
    if math.isfinite(p.rate):
        start = max(float(k), st.busy_until[0])
        wait = start - k
        if wait > p.queue_ticks:
            st.stat[LinkStat.OVERFLOW] += 1
            return False
        st.busy_until[0] = start + 1.0 / p.rate
    # 3. delay: base, slow variation, jitter
    base = p.delay + wait
    if p.vary > 0.0 and p.vary_period > 0.0:
        base += p.vary * math.sin(2.0 * math.pi * k / p.vary_period)
    delay = max(0.0, base + p.jitter * d[Draw.JITTER])
    if not _insert(st, k + int(round(delay)), row):
        return False
    # 4. duplication
    if d[Draw.DUP] < p.duplicate:
        st.stat[LinkStat.DUPLICATED] += 1
        _insert(st, k + int(round(max(0.0, base + p.jitter * d[Draw.DUP_JITTER]))), row)
    return True


@njit(cache=True)
def link_pop(k: int, st: LinkState, out: NDArray[np.float64]) -> bool:
    """Take the earliest packet due at or before tick ``k`` (ties in send order) into ``out``."""
    best = -1
    for i in range(st.due.shape[0]):
        if 0 <= st.due[i] <= k and (best < 0 or st.due[i] < st.due[best] or (
                st.due[i] == st.due[best] and st.order[i] < st.order[best])):
            best = i
    if best < 0:
        return False
    for j in range(out.shape[0]):
        out[j] = st.payload[best, j]
    st.due[best] = -1
    st.stat[LinkStat.DELIVERED] += 1
    return True
