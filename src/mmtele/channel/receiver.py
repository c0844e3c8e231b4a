"""The receiver's rule: which arriving packet a side takes, and how old a packet is.

One rule for the simulated channel and the live wire (:mod:`mmtele.runtime.wire`, which checks a
frame's bytes first and then applies this rule). A packet of the right kind is taken only if it is
the newest from the current sender:

1. another kind than the receiver's: refused (``wrong_kind``);
2. older than ``max_age`` by the receiver's clock: ``late``;
3. from another session than the last taken (a sender that restarted, or an old capture
   replayed): taken if its stamp is newer than the last taken, else ``replayed``;
4. the sequence number last taken again: ``duplicate``; an older one: ``out_of_order``.

Every refusal is counted by its reason; a taken packet becomes the reference for the next. The
state is three small arrays (:class:`RxState`), so compiled loops and Python run the same rule.

**A packet's age** is the receiver's time now minus the sender's stamp, :func:`packet_age`: the
simulation and a live side measure it the same way (a live side across machines needs their
clocks in step, chrony or PTP). The operator side's link-loss fade and the ``param_age_rx``
column use it.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit
from numpy.typing import NDArray

REASONS = ("truncated", "magic", "version", "kind", "length", "checksum", "stamp", "wrong_kind",
           "replayed", "duplicate", "out_of_order", "late")
"""Why a packet is refused; reason code ``i + 1`` is ``REASONS[i]`` (0: accepted). The first
seven are the wire's, for frames whose bytes are unusable."""
R_TRUNCATED, R_MAGIC, R_VERSION, R_KIND, R_LENGTH, R_CHECKSUM, R_STAMP, R_WRONG_KIND, \
    R_REPLAYED, R_DUPLICATE, R_OUT_OF_ORDER, R_LATE = range(1, len(REASONS) + 1)

# the receiver's state: integers (kind, session or -1, accepted, then a count per reason), the
# last accepted sequence number, and floats (max_age [s], last accepted stamp [s])
RX_KIND, RX_SESSION, RX_ACCEPTED, RX_COUNTS = 0, 1, 2, 3
RX_MAX_AGE, RX_LAST_STAMP = 0, 1


class RxState(NamedTuple):
    """A receiver's state."""

    i: NDArray[np.int64]  # RX_KIND, RX_SESSION, RX_ACCEPTED, then a count per reason
    seq: NDArray[np.uint64]  # (1,) last sequence number taken
    f: NDArray[np.float64]  # RX_MAX_AGE [s], RX_LAST_STAMP [s]


def rx_state(kind: int, max_age: float) -> RxState:
    """A receiver of packets of ``kind`` that refuses those older than ``max_age`` [s]."""
    i = np.zeros(RX_COUNTS + len(REASONS), dtype=np.int64)
    i[RX_KIND] = kind
    i[RX_SESSION] = -1
    return RxState(i, np.zeros(1, dtype=np.uint64), np.array([max_age, -np.inf]))


@njit(cache=True)
def packet_age(now: float, stamp: float) -> float:
    """How old [s] a packet stamped ``stamp`` by its sender is at the receiver's time ``now``."""
    return now - stamp


@njit(cache=True)
def rx_rule(rx_i: NDArray[np.int64], rx_seq: NDArray[np.uint64], rx_f: NDArray[np.float64],
            kind: int, session: int, seq: np.uint64, stamp: float, now: float) -> int:
    """The rule on one packet at the receiver's time ``now`` [s]: 0 (and the packet becomes the
    reference) or the reason code of its refusal, counted."""
    r = 0
    if kind != rx_i[RX_KIND]:
        r = R_WRONG_KIND
    elif packet_age(now, stamp) > rx_f[RX_MAX_AGE]:
        r = R_LATE
    elif session != rx_i[RX_SESSION]:  # a new sender, or an old capture replayed
        r = 0 if stamp > rx_f[RX_LAST_STAMP] else R_REPLAYED
    elif seq == rx_seq[0]:
        r = R_DUPLICATE
    elif seq < rx_seq[0]:
        r = R_OUT_OF_ORDER
    if r == 0:
        rx_i[RX_SESSION] = session
        rx_seq[0] = seq
        rx_f[RX_LAST_STAMP] = stamp
        rx_i[RX_ACCEPTED] += 1
        return 0
    rx_i[RX_COUNTS + r - 1] += 1
    return r


@njit(cache=True)
def rx_take(rx: RxState, kind: int, row: NDArray[np.float64], now: float) -> bool:
    """The rule on a packet row of the simulated channel (SEQ and STAMP first; one sender, session
    0): True if taken."""
    return rx_rule(rx.i, rx.seq, rx.f, kind, 0, np.uint64(row[0]), row[1], now) == 0


def rx_counts(rx: RxState) -> dict[str, int]:
    """Packets accepted, and refused by reason."""
    out = {"accepted": int(rx.i[RX_ACCEPTED])}
    out.update({r: int(rx.i[RX_COUNTS + j]) for j, r in enumerate(REASONS)})
    return out
