"""The receiver's rule: which arriving packet a side takes, and how old a packet is.

One rule for the simulated channel and the live wire (:mod:`mmtele.runtime.wire`, which checks a
frame's bytes first and then applies this rule). A packet of the right kind is taken only if it is
the newest from the current sender:

1. another kind than the receiver's: refused (``wrong_kind``);
2. of another session than the one a handshake agreed (:func:`rx_expect`; an old capture, a
   stale sender): ``other_session``;
3. older than ``max_age`` by the receiver's clock: ``late``; stamped more than the ``future``
   tolerance ahead of it: ``future``;
4. a field outside its box (:mod:`mmtele.channel.checks`; NaN, infinite, out of range):
   ``range``;
5. within the session, the sequence number last taken again: ``duplicate``; an older one:
   ``out_of_order``.

A packet of a new session (the first after a handshake) is taken as that session's first, what
ever its stamp or sequence number, so no packet of an old session, however stamped, holds the
new one back.

Every refusal is counted by its reason; a taken packet becomes the reference for the next. The
state is three small arrays (:class:`RxState`), so compiled loops and Python run the same rule.

**A packet's age** is the receiver's time now minus the sender's stamp taken into the receiver's
clock (the stamp plus the offset the handshake measured, ``RX_OFFSET``; 0 in the simulation),
:func:`packet_age`: the simulation and a live side measure it the same way. The operator
side's link-loss fade and the ``param_age_rx`` column use it.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit
from numpy.typing import NDArray

from mmtele.channel.checks import FieldBox, fields_ok, open_box

REASONS = ("truncated", "magic", "version", "kind", "length", "checksum", "stamp", "wrong_kind",
           "other_session", "duplicate", "out_of_order", "late", "future", "range",
           "unauthenticated", "bad_mac")
"""Why a packet is refused; reason code ``i + 1`` is ``REASONS[i]`` (0: accepted). The first
seven are the wire's, for frames whose bytes are unusable; the last two the link's, for frames
that fail authentication (:mod:`mmtele.runtime.auth`) before they reach the receiver."""
R_TRUNCATED, R_MAGIC, R_VERSION, R_KIND, R_LENGTH, R_CHECKSUM, R_STAMP, R_WRONG_KIND, \
    R_SESSION, R_DUPLICATE, R_OUT_OF_ORDER, R_LATE, R_FUTURE, R_RANGE, R_UNAUTHENTICATED, \
    R_BAD_MAC = range(1, len(REASONS) + 1)

# the receiver's state: integers (kind, whether a session is expected, whether a packet was taken,
# accepted, then a count per reason); unsigned (the last sequence number taken, the expected
# session, the last taken packet's session); floats (max_age [s], the last taken stamp [s], the
# offset from the sender's clock to the receiver's [s], how far ahead a stamp may be [s])
RX_KIND, RX_EXPECT, RX_HAVE, RX_ACCEPTED, RX_COUNTS = 0, 1, 2, 3, 4
U_SEQ, U_EXPECT, U_SESSION = 0, 1, 2
RX_MAX_AGE, RX_LAST_STAMP, RX_OFFSET, RX_FUTURE = 0, 1, 2, 3


class RxState(NamedTuple):
    """A receiver's state and the box of its packets' fields (:mod:`mmtele.channel.checks`)."""

    i: NDArray[np.int64]  # RX_KIND, RX_EXPECT, RX_HAVE, RX_ACCEPTED, then a count per reason
    seq: NDArray[np.uint64]  # U_SEQ, U_EXPECT, U_SESSION
    f: NDArray[np.float64]  # RX_MAX_AGE, RX_LAST_STAMP, RX_OFFSET, RX_FUTURE [s]
    box: FieldBox


def rx_state(kind: int, max_age: float, box: FieldBox | None = None,
             future: float = math.inf) -> RxState:
    """A receiver of packets of ``kind`` that refuses those older than ``max_age`` [s], stamped
    more than ``future`` [s] ahead, or with a field outside ``box`` (None: any finite value).
    It takes packets of any session until :func:`rx_expect` names one."""
    i = np.zeros(RX_COUNTS + len(REASONS), dtype=np.int64)
    i[RX_KIND] = kind
    return RxState(i, np.zeros(3, dtype=np.uint64), np.array([max_age, -np.inf, 0.0, future]),
                   open_box() if box is None else box)


def rx_expect(rx: RxState, session: int, offset: float = 0.0, future: float | None = None,
              ) -> None:
    """From now on take packets of ``session`` only (the one a handshake agreed), with the
    clock ``offset`` [s] (receiver's clock minus sender's) and, if given, a new ``future``
    tolerance [s]. The compiled receiver reads these slots on its next packet."""
    rx.f[RX_OFFSET] = offset
    if future is not None:
        rx.f[RX_FUTURE] = future
    rx.seq[U_EXPECT] = np.uint64(session)
    rx.i[RX_EXPECT] = 1


@njit(cache=True)
def packet_age(now: float, stamp: float) -> float:
    """How old [s] a packet stamped ``stamp`` (in the receiver's clock) is at its time ``now``."""
    return now - stamp


@njit(cache=True)
def rx_rule(rx_i: NDArray[np.int64], rx_u: NDArray[np.uint64], rx_f: NDArray[np.float64],
            lo: NDArray[np.float64], hi: NDArray[np.float64], nan_ok: NDArray[np.int64],
            speed: float, kind: int, session: np.uint64, row: NDArray[np.float64], n: int,
            now: float) -> int:
    """The rule on one packet ``row`` (``n`` fields, SEQ and STAMP first) at the receiver's time
    ``now`` [s]: 0 (and the packet becomes the reference) or the reason code of its refusal,
    counted. Nothing of the state changes on a refusal."""
    seq = np.uint64(row[0])
    local = row[1] + rx_f[RX_OFFSET]  # the stamp in the receiver's clock
    r = 0
    if kind != rx_i[RX_KIND]:
        r = R_WRONG_KIND
    elif rx_i[RX_EXPECT] == 1 and session != rx_u[U_EXPECT]:
        r = R_SESSION  # another session than the handshake's: an old capture, a stale sender
    elif packet_age(now, local) > rx_f[RX_MAX_AGE]:
        r = R_LATE
    elif local - now > rx_f[RX_FUTURE]:
        r = R_FUTURE
    elif not fields_ok(kind, row, n, lo, hi, nan_ok, speed):
        r = R_RANGE
    elif rx_i[RX_HAVE] == 1 and session == rx_u[U_SESSION]:
        if seq == rx_u[U_SEQ]:
            r = R_DUPLICATE
        elif seq < rx_u[U_SEQ]:
            r = R_OUT_OF_ORDER
    if r == 0:  # a packet of a new session is taken as its first
        rx_i[RX_HAVE] = 1
        rx_u[U_SESSION] = session
        rx_u[U_SEQ] = seq
        rx_f[RX_LAST_STAMP] = row[1]
        rx_i[RX_ACCEPTED] += 1
        return 0
    rx_i[RX_COUNTS + r - 1] += 1
    return r


@njit(cache=True)
def rx_take(rx: RxState, kind: int, row: NDArray[np.float64], now: float) -> bool:
    """The rule on a packet row of the simulated channel (SEQ and STAMP first; one sender, session
    0): True if taken."""
    b = rx.box
    return rx_rule(rx.i, rx.seq, rx.f, b.lo, b.hi, b.nan_ok, b.speed, kind, np.uint64(0), row,
                   row.shape[0], now) == 0


def rx_counts(rx: RxState) -> dict[str, int]:
    """Packets accepted, and refused by reason."""
    out = {"accepted": int(rx.i[RX_ACCEPTED])}
    out.update({r: int(rx.i[RX_COUNTS + j]) for j, r in enumerate(REASONS)})
    return out
