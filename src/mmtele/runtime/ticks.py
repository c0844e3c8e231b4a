"""One live tick of each side, and each side's whole loop, compiled.

A tick of the operator side or of the robot side is the simulation's own steps
(:func:`~mmtele.experiment.loop.operator_step`, :func:`~mmtele.experiment.loop.robot_step`, the
packet and record functions) between the compiled wire codec of :mod:`mmtele.runtime.wire`:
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

What a tick needs of the link is one :class:`Wire`: the inbox ring the link writes, the
receiver's state, the side's own bookkeeping ``st`` (slots ``ST_*``, so the loop and the Python
side read the same numbers) and the outgoing frame.
"""

from __future__ import annotations

import math
import warnings
from typing import Any, NamedTuple

import numpy as np
from numba import njit, objmode
from numba.core.errors import NumbaWarning
from numpy.typing import NDArray

from mmtele.channel.packets import CommandPacket, ParamPacket
from mmtele.estimation.pipeline import Estimators, Filters, InputGate, RobotSideConfig
from mmtele.experiment.loop import (
    Config,
    Sensors,
    command_packet,
    operator_step,
    param_packet,
    record_operator_side,
    record_robot_side,
    record_robot_truth,
    record_sequences,
    robot_step,
)
from mmtele.experiment.record import Col
from mmtele.master.architectures import ArchParams
from mmtele.master.device import HandParams
from mmtele.master.local_models import RenderParams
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
from mmtele.sim.plant import PlantParams

# numba notes, when it compiles the loops, that their objmode blocks run with the GIL: they are
# meant to (the I/O in Python), and nothing here is parallel
warnings.filterwarnings("ignore", message="Code running in object mode won't allow parallel",
                        category=NumbaWarning)

# the side's bookkeeping, in st
ST_T_START = 0  # perf_counter time [s] the side's t counts from: its clock's start (or tick 0's)
ST_LAST_ARRIVAL = 1  # local arrival time of the newest frame taken [s]; -inf: none yet
ST_HAVE = 2  # operator: a parameter packet has been taken
ST_LOST = 3  # operator: the link counts as lost
ST_SENT = 4  # frames sent (the robot side's are also its parameter packets' sequence numbers)
ST_HELD_SINCE = 5  # robot: since when it holds without commands [s]; NaN: it does not
ST_LONGEST_HOLD = 6  # robot: the longest such hold [s]
ST_N_DETECTED = 7  # operator: link losses detected
ST_N_ZERO = 8  # operator: of those, faded to zero (or back before zero)
ST_N_RECOVERED = 9  # operator: link recoveries
ST_GAIN = 10  # operator: the fade gain of the last tick
ST_SIZE = 11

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
    row: F  # a decoded frame's packet row
    head: NDArray[np.uint64]  # its kind, session, sequence number
    st: F  # the side's bookkeeping, ST_*
    out: NDArray[np.uint8]  # the frame to send
    ob: NDArray[np.uint8]  # the outbox ring (mmtele.runtime.transport.Outbox)
    ob_len: NDArray[np.int64]
    ob_idx: NDArray[np.int64]
    ob_fd: int  # its eventfd (-1: none)
    ob_one: NDArray[np.uint64]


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
        if rx_accept(wr.rx_i, wr.rx_seq, wr.rx_f, wr.ring[i], wr.ring_len[i], wall, wr.row,
                     wr.head) == 0:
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
def operator_tick(k: int, now: float, wall: float, wr: Wire, ev: F, session: int,
                  link_timeout: float, params: F, cmd: F, cfg: Config, dev: F, sp_p: F, sp_v: F,
                  sp_w: F, sp_wdot: F, sp_a: F, g_W: F, rp: RenderParams, hp: HandParams,
                  ap: ArchParams, ast: F, fade: F, po_energy: F, rend: F, a_m: F,
                  rec: F) -> int:
    """One tick of the operator side at local time ``now`` [s, perf_counter] and wall time
    ``wall`` [s]: take the parameter frames that arrived, render, fade on link loss, move the
    device, record row ``k``, encode the command frame into ``wr.out``; returns its length."""
    st = wr.st
    if _take(k, now, wall, wr, params):
        st[ST_HAVE] = 1.0
    have = st[ST_HAVE] != 0.0
    age = now - st[ST_LAST_ARRIVAL] if have else math.inf
    j = min(k, sp_p.shape[0] - 1)  # past the script's end the operator holds still
    gain = operator_step(cfg, dev, params, have, age, sp_p[j], sp_v[j], sp_w[j], sp_wdot[j],
                         sp_a[j], g_W, rp, hp, ap, ast, fade, po_energy, cfg.h, rend, a_m)
    t = now - st[ST_T_START]
    _watch(k, t, have and age > link_timeout, gain, st, ev)
    st[ST_GAIN] = gain
    if k < rec.shape[0]:
        rec[k, Col.T] = t  # when the tick ran, from the side's start
        record_operator_side(rec, k, cfg.hand_mode, dev, sp_p[j], sp_v[j], sp_w[j], sp_wdot[j],
                             params, have, age, rend, gain, po_energy, a_m, ast)
    command_packet(cfg, dev, sp_p[j], sp_v[j], sp_w[j], sp_wdot[j], ast, ap, k, wall, cmd)
    if k < rec.shape[0]:
        record_sequences(rec, k, cmd[CommandPacket.SEQ], math.nan, math.nan,
                         params[ParamPacket.SEQ] if have else math.nan)
    st[ST_SENT] += 1.0
    return encode_into(KIND_COMMAND, session, cmd, wr.out)


@njit(cache=True)
def robot_tick(k: int, now: float, wall: float, wr: Wire, session: int, link_timeout: float,
               packet_period: int, held: F, arch: int, ast: F, ap: ArchParams, x: F,
               pp: PlantParams, sensors: Sensors, h: float, rcfg: RobotSideConfig,
               gate: InputGate, filters: Filters, est: Estimators, u: F, truth: F, y: F, ro: F,
               p_cmd: F, v_cmd: F, par: F, rec: F) -> int:
    """One tick of the robot side: take the command frames that arrived (without one the last
    is held: the arm keeps its pose and the gripper its width), step the robot, its sensors,
    filters and estimators, record row ``k``, and encode a parameter frame into ``wr.out`` when
    one is due; returns its length (0: none due)."""
    st = wr.st
    _take(k, now, wall, wr, held)
    silent = now - st[ST_LAST_ARRIVAL] > link_timeout
    if silent and wr.rx_i[RX_ACCEPTED] > 0:  # commands came once, and stopped
        if math.isnan(st[ST_HELD_SINCE]):
            st[ST_HELD_SINCE] = now
        st[ST_LONGEST_HOLD] = max(st[ST_LONGEST_HOLD], now - st[ST_HELD_SINCE])
    else:
        st[ST_HELD_SINCE] = math.nan
    w_cmd = robot_step(k, arch, ast, held, ap, x, pp, sensors, h, rcfg, gate, filters, est, u,
                       truth, y, ro, p_cmd, v_cmd)
    send = k % packet_period == 0
    if send:
        st[ST_SENT] += 1.0
        param_packet(ro, st[ST_SENT], wall, par)
    if k < rec.shape[0]:
        rec[k, Col.T] = now - st[ST_T_START]  # when the tick ran, from the side's start
        record_robot_side(rec, k, y, ro)
        record_robot_truth(rec, k, u, truth, pp, p_cmd, w_cmd)
        record_sequences(rec, k, math.nan,
                         held[CommandPacket.SEQ] if wr.rx_i[RX_ACCEPTED] > 0 else math.nan,
                         par[ParamPacket.SEQ] if send else math.nan, math.nan)
    return encode_into(KIND_PARAMS, session, par, wr.out) if send else 0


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
def operator_run(slot: int, n_ticks: int, clk: NDArray[np.int64], lateness: NDArray[np.int64],
                 cost: NDArray[np.int64], ts: NDArray[np.int64], wr: Wire, ev: F, session: int,
                 link_timeout: float, params: F, cmd: F, cfg: Config, dev: F, sp_p: F, sp_v: F,
                 sp_w: F, sp_wdot: F, sp_a: F, g_W: F, rp: RenderParams, hp: HandParams,
                 ap: ArchParams, ast: F, fade: F, po_energy: F, rend: F, a_m: F,
                 rec: F) -> int:
    """The operator side's loop on the clock ``clk``: ``n_ticks`` ticks, or until the loop
    object says stop; returns the ticks run. The GIL is released except in the I/O calls."""
    ran = 0
    wr.st[ST_T_START] = clk[C_T0] * 1e-9  # t counts from the clock's start, not the first wake
    for k in range(n_ticks):
        if k > 0 and k % IO_EVERY == 0:
            with objmode(go="int64"):
                go = _io(slot, k)
            if go == 0:
                break
        now = clock_wait(clk, lateness, ts)
        clock_begin(clk, ts)
        wall = now_ns(CLOCK_REALTIME, ts)
        n_out = operator_tick(k, now * 1e-9, wall * 1e-9, wr, ev, session, link_timeout, params,
                              cmd, cfg, dev, sp_p, sp_v, sp_w, sp_wdot, sp_a, g_W, rp, hp, ap,
                              ast, fade, po_energy, rend, a_m, rec)
        if n_out > 0:
            outbox_push(wr, n_out)
        clock_end(clk, cost, ts)
        ran = k + 1
    with objmode():
        _io_end(slot)
    return ran


@njit(cache=True, nogil=True)
def robot_run(slot: int, n_ticks: int, clk: NDArray[np.int64], lateness: NDArray[np.int64],
              cost: NDArray[np.int64], ts: NDArray[np.int64], wr: Wire, session: int,
              link_timeout: float, packet_period: int, held: F, arch: int, ast: F,
              ap: ArchParams, x: F, pp: PlantParams, sensors: Sensors, h: float,
              rcfg: RobotSideConfig, gate: InputGate, filters: Filters, est: Estimators, u: F,
              truth: F, y: F, ro: F, p_cmd: F, v_cmd: F, par: F, rec: F) -> int:
    """The robot side's loop on the clock ``clk``: ``n_ticks`` ticks, or until the loop object
    says stop; returns the ticks run. The GIL is released except in the I/O calls."""
    ran = 0
    wr.st[ST_T_START] = clk[C_T0] * 1e-9  # t counts from the clock's start, not the first wake
    for k in range(n_ticks):
        if k > 0 and k % IO_EVERY == 0:
            with objmode(go="int64"):
                go = _io(slot, k)
            if go == 0:
                break
        now = clock_wait(clk, lateness, ts)
        clock_begin(clk, ts)
        wall = now_ns(CLOCK_REALTIME, ts)
        n_out = robot_tick(k, now * 1e-9, wall * 1e-9, wr, session, link_timeout, packet_period,
                           held, arch, ast, ap, x, pp, sensors, h, rcfg, gate, filters, est, u,
                           truth, y, ro, p_cmd, v_cmd, par, rec)
        if n_out > 0:
            outbox_push(wr, n_out)
        clock_end(clk, cost, ts)
        ran = k + 1
    with objmode():
        _io_end(slot)
    return ran
