"""A constant-delay channel carrying fixed-layout packets, one direction per instance.

A packet is a row of floats whose layout is :class:`CommandPacket` (operator to robot) or
:class:`ParamPacket` (robot to operator); both start with a sequence number and the sender's
timestamp [s]. A packet sent at tick ``k`` is delivered at tick ``k + D`` with ``D`` the one-way
delay in ticks, never earlier (``tests/test_channel.py`` checks this as a property).

The queue is a ring buffer so the compiled simulation loop can use it without allocating. A full
queue refuses the packet and counts it as an overflow (the builder sizes it so that a constant
delay never overflows).

Receivers keep the newest packet by sequence number: a packet whose sequence number is not larger
than the last accepted one is dropped and counted (a constant delay never reorders; the rule is
there for the channels of later impairments).
"""

from __future__ import annotations

from enum import IntEnum

import numpy as np
from numba import njit
from numpy.typing import NDArray


class CommandPacket(IntEnum):
    """Operator-to-robot command: pose and grip, like a PoseStamped + TwistStamped + width."""

    SEQ = 0
    STAMP = 1  # sender time [s]
    P = 2  # commanded position [m], 3 entries
    V = 5  # commanded velocity [m/s], 3 entries
    W = 8  # commanded gripper width [m]
    N_FIELDS = 9


class ParamPacket(IntEnum):
    """Robot-to-operator parameter packet: both sub-models, how far to trust each parameter
    (standard deviation and identifiability bits), the geometry."""

    SEQ = 0
    STAMP = 1  # time of the estimate [s]
    K = 2  # stiffness [N/m^n]
    B = 3  # damping [N s/m^(n+1)]
    N_EXP = 4  # Hunt-Crossley exponent [-]
    W0 = 5  # undeformed object width [m]
    M = 6  # mass [kg] per world axis, 3 entries (equal when one mass is estimated)
    STD_K = 9  # standard deviations of the estimates (NaN: not assessed)
    STD_B = 10
    STD_N = 11
    STD_M = 12
    FLAGS_FLEX = 13  # identifiable bits: K, B, n, w0 (-1: not assessed)
    FLAGS_INERT = 14  # identifiable bits: m, b_x, b_y, b_z (-1: not assessed)
    N_FIELDS = 15


@njit(cache=True)
def queue_push(
    due: NDArray[np.int64],
    payload: NDArray[np.float64],
    meta: NDArray[np.int64],
    due_tick: int,
    row: NDArray[np.float64],
) -> bool:
    """Enqueue ``row`` for delivery at ``due_tick``. ``meta = [head, count, overflows]``."""
    cap = due.shape[0]
    if meta[1] >= cap:
        meta[2] += 1
        return False
    tail = (meta[0] + meta[1]) % cap
    due[tail] = due_tick
    for i in range(row.shape[0]):
        payload[tail, i] = row[i]
    meta[1] += 1
    return True


@njit(cache=True)
def queue_pop_ready(
    due: NDArray[np.int64],
    payload: NDArray[np.float64],
    meta: NDArray[np.int64],
    tick: int,
    out: NDArray[np.float64],
) -> bool:
    """Dequeue the oldest packet if it is due at or before ``tick``; copy it into ``out``."""
    if meta[1] == 0:
        return False
    head = meta[0]
    if due[head] > tick:
        return False
    for i in range(out.shape[0]):
        out[i] = payload[head, i]
    meta[0] = (head + 1) % due.shape[0]
    meta[1] -= 1
    return True


class DelayLine:
    """One direction of the channel with a constant delay of ``delay_ticks``.

    Ports: input a packet row at tick ``k``; output the packets due at tick ``k``.
    """

    def __init__(self, delay_ticks: int, n_fields: int, capacity: int) -> None:
        if delay_ticks < 0:
            raise ValueError(f"delay must be >= 0 ticks, got {delay_ticks}")
        self.delay_ticks = int(delay_ticks)
        self.due = np.zeros(capacity, dtype=np.int64)
        self.payload = np.zeros((capacity, n_fields))
        self.meta = np.zeros(3, dtype=np.int64)

    def send(self, k: int, row: NDArray[np.float64]) -> bool:
        """Send ``row`` at tick ``k``; False if the queue was full (counted)."""
        return bool(
            queue_push(self.due, self.payload, self.meta, k + self.delay_ticks,
                       np.asarray(row, float))
        )

    def receive(self, k: int) -> list[NDArray[np.float64]]:
        """All packets due at tick ``k``, oldest first."""
        out = []
        row = np.empty(self.payload.shape[1])
        while queue_pop_ready(self.due, self.payload, self.meta, k, row):
            out.append(row.copy())
        return out

    @property
    def overflows(self) -> int:
        return int(self.meta[2])
