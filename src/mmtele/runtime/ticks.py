"""One live tick of each side, and each side's whole loop, compiled.

A tick of the operator side or of the robot side is the simulation's own steps (the side's steps
of :mod:`mmtele.operator.side` and :mod:`mmtele.robot.side` around its simulated backend, and the
record writers of :mod:`mmtele.simulation.recorders`) between the compiled wire codec of
:mod:`mmtele.runtime.wire`:
the frames that arrived are decoded and checked, the step runs, the outgoing frame is encoded.
:func:`operator_tick` and :func:`robot_tick` are that tick; :class:`~mmtele.runtime.sides`
calls them one at a time (tests, lockstep runs), and :func:`operator_run` and :func:`robot_run`
call them in a compiled loop without the GIL: it keeps time with the compiled clock of
:mod:`mmtele.runtime.clock`, reads the frames the link's thread writes into the side's inbox
ring, and hands each outgoing frame to the link's sending thread through an outbox ring. It
leaves compiled code every ``IO_EVERY`` ticks only, outside the ticks' measured cost, for what
needs Python (the journal, the live view, a request to stop), through the ``objmode`` hook
:func:`_io`.

Why the loop is compiled rather than written in Python: a Python loop hands the blocks' state
(named tuples of some eighty arrays) to compiled code on every call, and after each sleep the
interpreter's and the state's memory is cold. Measured on a two-core machine, that made a tick
three to four times dearer than the same work done back to back. In a compiled loop the state
is unpacked once per run and each tick touches only what its steps touch.

A tick takes a handful of bundles: the side (:class:`~mmtele.robot.side.RobotSide` or
:class:`~mmtele.operator.side.OperatorSide`), its backend, one :class:`Wire` (the inbox ring the
link writes, the receiver's state, the side's own bookkeeping ``st`` in slots ``ST_*`` so the loop
and the Python side read the same numbers, the outgoing frame) and the record; a loop adds its
:class:`Clock`.
"""

from __future__ import annotations

import math
import warnings
from typing import Any, NamedTuple

import numpy as np
from numba import njit, objmode
from numba.core.errors import NumbaWarning
from numpy.typing import NDArray

from mmtele.backends.sim_device import SimDevice, sim_device_read, sim_device_write
from mmtele.backends.sim_robot import SimRobot, sim_robot_read, sim_robot_write
from mmtele.channel.checks import FieldBox
from mmtele.channel.packets import CommandPacket, ParamPacket
from mmtele.channel.receiver import RX_OFFSET, packet_age
from mmtele.operator.side import OperatorSide, command_packet, operator_step
from mmtele.record import Col
from mmtele.robot.processing import note_span
from mmtele.robot.side import RobotSide, robot_control, robot_listen, robot_side_finish
from mmtele.runtime.clock import (
    C_T0,
    CLOCK_REALTIME,
    clock_begin,
    clock_end,
    clock_wait,
    load_acquire,
    notify,
    now_ns,
    store_release,
)
from mmtele.runtime.wire import KIND_COMMAND, KIND_PARAMS, RX_ACCEPTED, encode_into, rx_accept
from mmtele.seam import N_SENSOR, RobotMeasurement
from mmtele.simulation.recorders import (
    record_device_state,
    record_operator_tick,
    record_robot_tick,
    record_sim_device,
    record_sim_robot,
)

# numba notes, when it compiles the loops, that their objmode blocks run with the GIL: they are
# meant to (the I/O in Python), and nothing here is parallel
warnings.filterwarnings("ignore", message="Code running in object mode won't allow parallel",
                        category=NumbaWarning)

# the side's bookkeeping, in st
ST_T_START = 0  # perf_counter time [s] the side's t counts from: its clock's start (or tick 0's)
ST_LAST_ARRIVAL = 1  # local arrival time of the newest frame taken [s]; -inf: none yet
ST_HAVE = 2  # operator: a parameter packet has been taken
ST_LOST = 3  # operator: the link counts as lost
ST_SENT = 4  # frames sent
ST_HELD_SINCE = 5  # robot: since when it holds without commands [s]; NaN: it does not
ST_LONGEST_HOLD = 6  # robot: the longest such hold [s]
ST_N_DETECTED = 7  # operator: link losses detected
ST_N_ZERO = 8  # operator: of those, faded to zero (or back before zero)
ST_N_RECOVERED = 9  # operator: link recoveries
ST_GAIN = 10  # operator: the fade gain of the last tick
ST_NO_SESSION = 11  # operator: ticks run before a session was agreed (no command sent)
ST_SIZE = 12

# operator: one row per link loss: detected [s], force zero [s] (NaN: back first), recovered [s],
# detected [tick], force zero [tick] (-1: back first)
EV_DETECTED, EV_ZERO, EV_RECOVERED, EV_DETECTED_TICK, EV_ZERO_TICK = range(5)
MAX_EVENTS = 256

# the inbox ring's counters: frames written (by the link's thread), read (by the tick), and lost
# to overrun
RING_WRITTEN, RING_READ, RING_OVERRUN = 0, 1, 2

F = NDArray[np.float64]


class Wire(NamedTuple):
    """A side's end of the link, as its compiled tick sees it."""

    ring: NDArray[np.uint8]  # (capacity, MAX_FRAME): the frames that arrived
    ring_len: NDArray[np.int64]  # their lengths
    ring_arrival: F  # their local arrival times [s, perf_counter]
    ring_idx: NDArray[np.int64]  # RING_WRITTEN, RING_READ, RING_OVERRUN
    rx_i: NDArray[np.int64]  # the receiver's state (mmtele.runtime.wire.Receiver)
    rx_seq: NDArray[np.uint64]
    rx_f: F
    box: FieldBox  # the fields' ranges (mmtele.channel.checks)
    row: F  # a decoded frame's packet row
    head: NDArray[np.uint64]  # its kind, session, sequence number
    st: F  # the side's bookkeeping, ST_*
    out: NDArray[np.uint8]  # the frame to send
    ob: NDArray[np.uint8]  # the outbox ring (mmtele.runtime.transport.Outbox)
    ob_len: NDArray[np.int64]
    ob_idx: NDArray[np.int64]
    ob_fd: int  # its eventfd, which wakes the link's sending thread
    ob_one: NDArray[np.uint64]
    sess: NDArray[np.uint64]  # (1,) the session the handshake agreed; 0: none yet, send nothing
    link_timeout: float  # how long without frames counts as a lost link [s]
    tx: F  # the packet row to send


class Clock(NamedTuple):
    """A loop's compiled clock (:mod:`mmtele.runtime.clock`) and what it measures."""

    clk: NDArray[np.int64]
    lateness: NDArray[np.int64]
    cost: NDArray[np.int64]
    ts: NDArray[np.int64]


def side_state() -> NDArray[np.float64]:
    st = np.zeros(ST_SIZE)
    st[ST_LAST_ARRIVAL] = -math.inf
    st[ST_HELD_SINCE] = math.nan
    st[ST_GAIN] = 1.0
    return st


@njit(cache=True)
def _take(k: int, now: float, wall: float, wr: Wire, into: F) -> bool:
    """Start the tick: every frame that arrived since the last tick (the inbox ring's slots
    from ``RING_READ`` to ``RING_WRITTEN``) through the receiver's rules, the newest good one
    into ``into``; True if one was taken. Frames the ring overwrote before they were read (a
    stall longer than the ring) are counted in ``ring_idx[RING_OVERRUN]``."""
    st = wr.st
    if k == 0 and st[ST_T_START] == 0.0:  # a loop on a clock has set it to the clock's start
        st[ST_T_START] = now
    cap = wr.ring.shape[0]
    idx = wr.ring_idx
    written = load_acquire(idx, RING_WRITTEN)  # the link's thread raises it
    first = idx[RING_READ]
    if written - first > cap:
        idx[RING_OVERRUN] += written - first - cap
        first = written - cap
    taken = False
    for f in range(first, written):
        i = f % cap
        if rx_accept(wr.rx_i, wr.rx_seq, wr.rx_f, wr.box, wr.ring[i], wr.ring_len[i], wall,
                     wr.row, wr.head) == 0:
            for j in range(into.shape[0]):
                into[j] = wr.row[j]
            st[ST_LAST_ARRIVAL] = wr.ring_arrival[i]
            taken = True
    idx[RING_READ] = written
    return taken


@njit(cache=True)
def _watch(k: int, t: float, lost: bool, gain: float, st: F, ev: F) -> None:
    """The operator side's account of link losses: when each was detected, when the force
    reached zero (or the link came back first), when it recovered."""
    n_det = int(st[ST_N_DETECTED])
    if lost and st[ST_LOST] == 0.0:
        if n_det < ev.shape[0]:
            ev[n_det, EV_DETECTED] = t
            ev[n_det, EV_DETECTED_TICK] = k
        n_det += 1
        st[ST_N_DETECTED] = n_det
    n_zero = int(st[ST_N_ZERO])
    if st[ST_LOST] != 0.0 and not lost:
        n_rec = int(st[ST_N_RECOVERED])
        if n_rec < ev.shape[0]:
            ev[n_rec, EV_RECOVERED] = t
        st[ST_N_RECOVERED] = n_rec + 1
        if n_zero < n_det:  # back before the force reached zero
            if n_zero < ev.shape[0]:
                ev[n_zero, EV_ZERO] = math.nan
                ev[n_zero, EV_ZERO_TICK] = -1
            n_zero += 1
    if lost and gain == 0.0 and n_zero < n_det:
        if n_zero < ev.shape[0]:
            ev[n_zero, EV_ZERO] = t
            ev[n_zero, EV_ZERO_TICK] = k
        n_zero += 1
    st[ST_N_ZERO] = n_zero
    st[ST_LOST] = 1.0 if lost else 0.0


@njit(cache=True)
def operator_tick_render(k: int, now: float, wall: float, wr: Wire, op: OperatorSide) -> float:
    """The first half of an operator tick, once the device has been read into ``op.ds``: the
    command packet, the parameter frames that arrived, the rendering and the fade on link
    loss (the forces for the device in ``op.force``); returns the newest parameters' age [s]
    (inf: none yet), the fade gain in ``wr.st[ST_GAIN]``."""
    st = wr.st
    command_packet(op, k, wall, wr.tx)
    if _take(k, now, wall, wr, op.params):
        op.have[0] = 1
        st[ST_HAVE] = 1.0
    have = op.have[0] == 1
    age = packet_age(wall, op.params[ParamPacket.STAMP] + wr.rx_f[RX_OFFSET]) if have \
        else math.inf
    st[ST_GAIN] = operator_step(op, age)
    return age


@njit(cache=True)
def operator_tick_finish(k: int, now: float, wr: Wire, ev: F, op: OperatorSide, age: float,
                         rec: F) -> int:
    """The second half, once the device has been written: the link-loss account, row ``k`` of
    the record (the operator side's columns, the device's state as read), and the command frame
    encoded into ``wr.out``; returns its length (0: no session yet)."""
    st = wr.st
    gain = st[ST_GAIN]
    have = op.have[0] == 1
    t = now - st[ST_T_START]
    _watch(k, t, have and age > wr.link_timeout, gain, st, ev)
    r = k % rec.shape[0]  # the record is a ring the journal drains
    rec[r, :] = math.nan  # a column the tick leaves unwritten reads NaN
    rec[r, Col.T] = t  # when the tick ran, from the side's start
    record_operator_tick(rec, r, op, age, gain, wr.tx[CommandPacket.SEQ],
                         op.params[ParamPacket.SEQ] if have else math.nan)
    record_device_state(rec, r, op.ds)
    if wr.sess[0] == 0:  # no session yet: nothing the robot side would take
        st[ST_NO_SESSION] += 1.0
        return 0
    st[ST_SENT] += 1.0
    return encode_into(KIND_COMMAND, wr.sess[0], wr.tx, wr.out)


@njit(cache=True)
def operator_tick(k: int, now: float, wall: float, wr: Wire, ev: F, op: OperatorSide,
                  dev: SimDevice, rec: F) -> int:
    """One tick of the operator side on the simulated device at local time ``now`` [s,
    perf_counter] and wall time ``wall`` [s]: read the device, :func:`operator_tick_render`,
    move the device, :func:`operator_tick_finish`, and the simulated device's truth into the
    record; returns the command frame's length. A device outside compiled code (an omega.7)
    runs the same two halves around its own read and write."""
    sim_device_read(k, dev, op.ds)
    age = operator_tick_render(k, now, wall, wr, op)
    sim_device_write(k, dev, op.force)
    n_out = operator_tick_finish(k, now, wr, ev, op, age, rec)
    record_sim_device(rec, k % rec.shape[0], k, dev)
    return n_out


_SENSORS = int(RobotMeasurement.SENSORS)
_SENSORS_END = _SENSORS + N_SENSOR
_STAMP = int(RobotMeasurement.STAMP)


@njit(cache=True)
def robot_tick_listen(k: int, now: float, wall: float, wr: Wire, ctl: Any) -> None:
    """The start of a robot tick: take the command frames that arrived, and without one for
    the link timeout brake to a stop and hold (the gripper keeps its width). ``ctl``: the robot
    side's control (``RobotSide.control``; the bundle alone, which is cheaper to pass from
    Python than the whole side)."""
    st = wr.st
    taken = _take(k, now, wall, wr, ctl.held)
    if robot_listen(ctl, taken, now):  # the operator lost: the robot side stops
        if math.isnan(st[ST_HELD_SINCE]):
            st[ST_HELD_SINCE] = now
        st[ST_LONGEST_HOLD] = max(st[ST_LONGEST_HOLD], now - st[ST_HELD_SINCE])
    else:
        st[ST_HELD_SINCE] = math.nan


@njit(cache=True)
def robot_tick_finish(k: int, now: float, wall: float, wr: Wire, rs: RobotSide, meas: F,
                      rec: F) -> int:
    """The end of a robot tick, once the backend has been read and commanded: the filters and
    estimators, row ``k`` of the record (the robot side's columns and the command followed), and
    a parameter frame encoded into ``wr.out`` when the send policy says one is due and a session
    is agreed; returns its length (0: none)."""
    st = wr.st
    ctl = rs.control
    # a backend on the robot's clock (a Franka robot) stamps its cycles: a tick that spans more
    # than one, the side having fallen behind, has its rates taken per unit of that clock
    note_span(rs.filters.span, meas[_STAMP], rs.cfg.h)
    # no session yet: nothing is sent, and the send policy waits (the first packet is number 1)
    send = robot_side_finish(k, meas[_SENSORS:_SENSORS_END], ctl, rs.send, rs.cfg, rs.gate,
                             rs.filters, rs.est, rs.ro, wall, wr.tx, wr.sess[0] != 0)
    if send:
        st[ST_SENT] += 1.0
    r = k % rec.shape[0]  # the record is a ring the journal drains
    rec[r, :] = math.nan  # a column the tick leaves unwritten reads NaN
    rec[r, Col.T] = now - st[ST_T_START]  # when the tick ran, from the side's start
    record_robot_tick(rec, r, meas[_SENSORS:_SENSORS_END], rs.ro, ctl.cmd,
                      ctl.held[CommandPacket.SEQ] if wr.rx_i[RX_ACCEPTED] > 0 else math.nan,
                      wr.tx[ParamPacket.SEQ] if send else math.nan)
    return encode_into(KIND_PARAMS, wr.sess[0], wr.tx, wr.out) if send else 0


@njit(cache=True)
def robot_tick(k: int, now: float, wall: float, wr: Wire, rs: RobotSide, robot: SimRobot,
               meas: F, rec: F) -> int:
    """One tick of the robot side on the simulated robot: :func:`robot_tick_listen`, the
    robot read, controlled and stepped, :func:`robot_tick_finish`, and the simulated robot's
    truth into the record; returns the length of the frame to send (0: none). A backend that is
    not compiled (MuJoCo, a driver) runs the same two halves around its own read and write
    (:func:`mmtele.runtime.sides.run_side`)."""
    robot_tick_listen(k, now, wall, wr, rs.control)
    sim_robot_read(k, robot, meas)
    robot_control(rs.control, meas)
    sim_robot_write(k, robot, rs.control.cmd, meas)
    n_out = robot_tick_finish(k, now, wall, wr, rs, meas, rec)
    record_sim_robot(rec, k % rec.shape[0], robot)
    return n_out


@njit(cache=True, nogil=True)
def outbox_push(wr: Wire, n: int) -> None:
    """Hand the ``n``-byte frame in ``wr.out`` to the link: into the outbox ring, and wake the
    sending thread."""
    w = wr.ob_idx[0]
    i = w % wr.ob.shape[0]
    for j in range(n):
        wr.ob[i, j] = wr.out[j]
    wr.ob_len[i] = n
    store_release(wr.ob_idx, 0, w + 1)
    notify(wr.ob_fd, wr.ob_one)


# The I/O the loops leave compiled code for, every IO_EVERY ticks, in Python: the compiled loops
# call _io through objmode with the number of their loop object, registered here while it runs.
LOOPS: dict[int, Any] = {}
IO_EVERY = 20
"""Ticks between the loops' calls into Python (the live view at 50 Hz, the journal, a stop)."""


def _io(slot: int, k: int) -> int:
    """Between ticks ``k - 1`` and ``k``: 1 to go on, 0 to stop."""
    return int(LOOPS[slot].between(k))


def _io_end(slot: int) -> None:
    LOOPS[slot].finish()


# The two loops differ only in the tick they call. One loop taking the tick as an argument
# would be shorter, but numba does not reuse its cache for a function passed as an argument:
# every process would compile it afresh (measured: 9 s before a side can start, against 2.4 s).
@njit(cache=True, nogil=True)
def operator_run(slot: int, n_ticks: int, c: Clock, wr: Wire, ev: F, op: OperatorSide,
                 dev: SimDevice, rec: F) -> int:
    """The operator side's loop on the clock ``c``: ``n_ticks`` ticks, or until the loop
    object says stop; returns the ticks run. The GIL is released except in the I/O calls."""
    ran = 0
    wr.st[ST_T_START] = c.clk[C_T0] * 1e-9  # t counts from the clock's start, not the first wake
    for k in range(n_ticks):
        if k > 0 and k % IO_EVERY == 0:
            with objmode(go="int64"):
                go = _io(slot, k)
            if go == 0:
                break
        now = clock_wait(c.clk, c.lateness, c.ts)
        clock_begin(c.clk, c.ts)
        wall = now_ns(CLOCK_REALTIME, c.ts)
        n_out = operator_tick(k, now * 1e-9, wall * 1e-9, wr, ev, op, dev, rec)
        if n_out > 0:
            outbox_push(wr, n_out)
        clock_end(c.clk, c.cost, c.ts)
        ran = k + 1
    with objmode():
        _io_end(slot)
    return ran


@njit(cache=True, nogil=True)
def robot_run(slot: int, n_ticks: int, c: Clock, wr: Wire, rs: RobotSide, robot: SimRobot,
              meas: F, rec: F) -> int:
    """The robot side's loop on the clock ``c``: ``n_ticks`` ticks, or until the loop object
    says stop; returns the ticks run. The GIL is released except in the I/O calls."""
    ran = 0
    wr.st[ST_T_START] = c.clk[C_T0] * 1e-9  # t counts from the clock's start, not the first wake
    for k in range(n_ticks):
        if k > 0 and k % IO_EVERY == 0:
            with objmode(go="int64"):
                go = _io(slot, k)
            if go == 0:
                break
        now = clock_wait(c.clk, c.lateness, c.ts)
        clock_begin(c.clk, c.ts)
        wall = now_ns(CLOCK_REALTIME, c.ts)
        n_out = robot_tick(k, now * 1e-9, wall * 1e-9, wr, rs, robot, meas, rec)
        if n_out > 0:
            outbox_push(wr, n_out)
        clock_end(c.clk, c.cost, c.ts)
        ran = k + 1
    with objmode():
        _io_end(slot)
    return ran
