"""The operator side and the robot side as processes of their own, on the simulation's blocks.

Each side builds its own bundle and its backend from a scenario with the simulation's builder
(:mod:`mmtele.simulation.builder`), and nothing of the other side: an operator side builds no
plant, sensors or estimators. Each tick calls the same compiled steps the simulation's loop calls
(:mod:`mmtele.robot.side`, :mod:`mmtele.operator.side`, the record writers): no model, estimator or
rendering is implemented twice. What
differs is around them: packets go out as :mod:`~mmtele.runtime.wire` frames over a real link,
arrive when they arrive, and the loop keeps wall-clock time with a :class:`TickClock`.

A side's tick is :func:`~mmtele.runtime.ticks.operator_tick` or
:func:`~mmtele.runtime.ticks.robot_tick`: decode, step, record, encode, all compiled.
:meth:`_Side.tick` calls it once (tests, lockstep runs); :func:`run_side` runs the side's
compiled loop, which leaves compiled code between ticks only for the I/O of :class:`_LoopIO`.

A side on a backend that is not compiled runs the same tick in two compiled halves around the
backend's own ``read`` and ``write`` (the seam of :mod:`mmtele.seam`), in a loop in
Python on the same clock: the robot side on the MuJoCo Panda (``robot.backend: mujoco``:
:func:`~mmtele.runtime.ticks.robot_tick_listen`, :func:`~mmtele.runtime.ticks.robot_tick_finish`),
whose step is a call into MuJoCo's library, which compiled code cannot make; the operator side on
a Force Dimension device (``operator_side.device.backend: omega``:
:func:`~mmtele.runtime.ticks.operator_tick_render`,
:func:`~mmtele.runtime.ticks.operator_tick_finish`), which is driven through its SDK. MuJoCo's
physics advances one tick per tick run, so a tick that misses its deadline delays the physics
against the wall clock, and the clock's figures count it. The device is opened and made safe
when the loop starts, and released when it ends, also after an error.

Timestamps on the wire are the sender's ``time.time()``; the handshake
(:mod:`mmtele.runtime.handshake`) measures each side's offset to the other's clock and
:meth:`_Side.agree` hands it to the receiver, so a packet's age is the receiver's wall time minus
the stamp taken into its clock (:func:`mmtele.channel.receiver.packet_age`), as in the
simulation: the operator side fades out when its newest parameters are older than
``link_timeout``. The robot side stops when no command has arrived for that long by its local
clock, and reports how long it held.
"""

from __future__ import annotations

import math
import os
import time
from abc import ABC, abstractmethod
from typing import Any

import numpy as np
from numpy.typing import NDArray

from mmtele.backends.registry import (
    SIMULATED_DEVICE,
    SIMULATED_ROBOT,
    device_kind,
    load,
    robot_kind,
)
from mmtele.channel.checks import box_for
from mmtele.channel.packets import ParamPacket
from mmtele.channel.receiver import rx_expect
from mmtele.fastcall import Bound
from mmtele.operator.render import Render
from mmtele.record import N_COLUMNS, Col
from mmtele.robot.processing import RobotOut
from mmtele.robot.safety import (
    SAFE_LOST,
    SAFE_REFLEX_T,
    safety_summary,
)
from mmtele.robot.side import robot_control
from mmtele.runtime import ticks
from mmtele.runtime.clock import C_T0, TickClock, host_pauses
from mmtele.runtime.ticks import (
    EV_DETECTED,
    EV_DETECTED_TICK,
    EV_RECOVERED,
    EV_ZERO,
    EV_ZERO_TICK,
    IO_EVERY,
    MAX_EVENTS,
    ST_GAIN,
    ST_HAVE,
    ST_LONGEST_HOLD,
    ST_N_DETECTED,
    ST_N_RECOVERED,
    ST_N_ZERO,
    ST_NO_SESSION,
    ST_SENT,
    ST_T_START,
    Clock,
    Wire,
    side_state,
)
from mmtele.runtime.transport import Inbox, Outbox
from mmtele.runtime.wire import KIND_COMMAND, KIND_PARAMS, MAX_FIELDS, MAX_FRAME, Receiver
from mmtele.scenario import Scenario
from mmtele.seam import N_RMEAS, S_F1, S_F_WRIST, S_W, RobotMeasurement
from mmtele.simulation.builder import (
    build_operator_side,
    build_robot_side,
    build_sim_device,
    build_sim_robot,
    samples_rejected,
)
from mmtele.simulation.tapes import PIECE, Tapes


class _Side(ABC):
    """What both sides hold: the scenario's blocks, a record of ``n_ticks`` rows, a receiver for
    the other side's frames, a session of its own, and an optional live view."""

    send: str
    receive: str
    tapes: Tapes

    def __init__(self, sc: Scenario, n_ticks: int, receive_kind: int, view: Any) -> None:
        if sc.operator_side.architecture != "mmt":
            raise ValueError("the live runtime runs model-mediated teleoperation only")
        self.sc = sc
        self.n = n_ticks
        self.view = view
        self._filled = min(PIECE, n_ticks)  # ticks the tapes hold (Tapes fills a piece first)
        # a ring of the newest rows, which the journal drains (JOURNAL_BLOCK rows at a time)
        self.rec = np.full((min(n_ticks, LIVE_RING), N_COLUMNS), np.nan)
        self.rx = Receiver(receive_kind, max_age=sc.channel.max_age,
                           box=box_for(receive_kind, sc.safety),
                           future=sc.safety.clock_tolerance)
        self.sess = np.zeros(1, dtype=np.uint64)  # the session agreed; 0: none yet
        self.st = side_state()
        self.inbox = Inbox()
        self.outbox = Outbox()
        b, o = self.inbox, self.outbox
        self.wire = Wire(b.data, b.length, b.arrival, b.idx, self.rx.rx_i, self.rx.rx_seq,
                         self.rx.rx_f, self.rx.box, np.zeros(MAX_FIELDS),
                         np.zeros(3, dtype=np.uint64), self.st,
                         np.zeros(MAX_FRAME, dtype=np.uint8), o.data, o.length, o.idx, o.fd,
                         o.one, self.sess, sc.link_timeout, np.zeros(MAX_FIELDS))
        self.out = self.wire.out
        self._tick = Bound(self._tick_function)

    _tick_function: Any
    _run_function: Any

    @property
    def session(self) -> int:
        """The session agreed with the peer (0: none yet)."""
        return int(self.sess[0])

    def agree(self, session: int, offset: float = 0.0, uncertainty: float = 0.0) -> None:
        """From now on take the peer's frames of ``session`` only, with their stamps taken into
        this side's clock by ``offset`` [s] (this side's clock minus the peer's, known to within
        ``uncertainty`` [s]), and send in it. The handshake (:mod:`mmtele.runtime.handshake`)
        calls this; a test that pairs two sides in one process may too."""
        rx_expect(self.rx.state, session, offset,
                  future=self.sc.safety.clock_tolerance + max(uncertainty, 0.0))
        self.sess[0] = np.uint64(session)

    @abstractmethod
    def _args(self) -> tuple[Any, ...]:
        """The side's own arguments of its compiled tick and loop, after the wire."""

    def tick(self, k: int, now: float, frames: list[tuple[float, bytes]],
             wall: float | None = None) -> bytes | None:
        """One tick at local time ``now`` [s, perf_counter] and wall time ``wall`` [s] (the
        clock the frames are stamped and aged by; None: ``time.time()``) with the frames that
        arrived; returns the frame to send, if one is due."""
        for arrival, data in frames:
            self.inbox.push(arrival, data)
        if k >= self._filled:  # the tapes, a piece ahead
            self._filled = min(k + PIECE, self.n)
            self.tapes.fill(k, self._filled)
        n_out = self._tick(k, now, time.time() if wall is None else wall, self.wire,
                           *self._args())
        if self.view is not None and self.view.due(k):
            self.publish(k)
        return self.out[:n_out].tobytes() if n_out else None

    backend: Any = None  # a backend outside compiled code; None: the simulated one
    ros2: Any = None  # a RecordPublisher (mmtele.ros2.publisher): the record on ROS 2 topics
    _push: Any = None

    def run(self, io: _LoopIO, clock: TickClock, n_ticks: int) -> int:
        """The compiled loop on ``clock`` for ``n_ticks`` ticks with ``io`` between them (with
        a backend outside compiled code, the same loop in Python); the ticks run."""
        if self.backend is not None:
            return self._run_python(io, clock, n_ticks)
        slot = id(io)
        ticks.LOOPS[slot] = io
        try:
            c = Clock(clock.clk, clock.lateness_ns, clock.cost_ns, clock.ts)
            return int(self._run_function(slot, n_ticks, c, self.wire, *self._args()))
        finally:
            del ticks.LOOPS[slot]

    def _run_python(self, io: _LoopIO, clock: TickClock, n_ticks: int) -> int:
        """The compiled loops' order, in Python, around a backend's own read and write."""
        wr, args = self.wire, self._args()
        wr.st[ST_T_START] = clock.clk[C_T0] * 1e-9
        ran = 0
        for k in range(n_ticks):
            if k > 0 and k % IO_EVERY == 0 and io.between(k) == 0:
                break
            now = clock.wait()
            clock.begin()
            n_out = self._tick(k, now, time.time(), wr, *args)
            if n_out > 0:
                self._push(wr, n_out)
            clock.end()
            ran = k + 1
        io.finish()
        return ran

    @abstractmethod
    def publish(self, k: int) -> None:
        """The side's newest tick ``k`` to the live view."""

    def _t(self, k: int) -> float:
        return float(self.rec[k % self.rec.shape[0], Col.T]) if k < self.n else math.nan

    def rows(self, k0: int, k1: int) -> NDArray[np.float64]:
        """The record of ticks ``k0`` to ``k1 - 1``, from the ring (which holds the newest
        ``LIVE_RING``)."""
        k1 = min(k1, self.n)
        if k1 - k0 > self.rec.shape[0]:
            raise ValueError(f"ticks {k0}-{k1} are no longer all in the record's ring")
        idx = np.arange(k0, k1) % self.rec.shape[0]
        return self.rec[idx]


class LiveOperatorSide(_Side):
    """The device, its local models and the rendering; sends commands, receives parameters."""

    send, receive = "cmd", "params"
    _tick_function = staticmethod(ticks.operator_tick)
    _run_function = staticmethod(ticks.operator_run)

    def __init__(self, sc: Scenario, n_ticks: int, view: Any = None) -> None:
        super().__init__(sc, n_ticks, KIND_PARAMS, view)
        self.side = build_operator_side(sc)
        self.device = build_sim_device(sc)
        self.tapes = Tapes(sc, device=self.device)
        self.ev = np.full((MAX_EVENTS, 5), np.nan)
        kind = device_kind(sc)
        if not kind.compiled:  # a device outside compiled code (an omega.7, through its SDK)
            assert kind.live is not None
            self.backend = load(kind.live)(sc)
            self._render = Bound(ticks.operator_tick_render)
            self._finish = Bound(ticks.operator_tick_finish)
            self._push = Bound(ticks.outbox_push)
            self._tick = self._backend_tick  # type: ignore[assignment]

    def _backend_tick(self, k: int, now: float, wall: float, wr: Wire, ev: Any, side: Any,
                      device: Any, rec: NDArray[np.float64]) -> int:
        """:func:`~mmtele.runtime.ticks.operator_tick` on :attr:`backend`: its read, the two
        compiled halves around its write."""
        be = self.backend
        be.read(k, side.ds)
        age = float(self._render(k, now, wall, wr, side))
        be.write(k, side.force)
        return int(self._finish(k, now, wr, ev, side, age, rec))

    def run(self, io: _LoopIO, clock: TickClock, n_ticks: int) -> int:
        if self.backend is None:
            return super().run(io, clock, n_ticks)
        self.backend.start()  # forces on, gravity compensation on, the limits set
        try:
            return super().run(io, clock, n_ticks)
        finally:
            self.backend.stop()  # zero force, forces off, closed: also after an error

    def _args(self) -> tuple[Any, ...]:
        return (self.ev, self.side, self.device, self.rec)

    @property
    def have(self) -> bool:
        return bool(self.st[ST_HAVE])

    @property
    def sent(self) -> int:
        return int(self.st[ST_SENT])

    def publish(self, k: int) -> None:
        r, p, have = self.side.rend, self.side.params, self.have
        self.view.publish({
            "t": self._t(k), "finger_force_N": r[Render.F_FINGER],
            "hand_force_x_N": r[Render.F_HAND], "hand_force_y_N": r[Render.F_HAND + 1],
            "hand_force_z_N": r[Render.F_HAND + 2], "fade": self.st[ST_GAIN],
            "K": p[ParamPacket.K] if have else math.nan,
            "B": p[ParamPacket.B] if have else math.nan,
            "n": p[ParamPacket.N_EXP] if have else math.nan,
            "m": p[ParamPacket.M] if have else math.nan,
            "param_age_s": self.rec[k % self.rec.shape[0], Col.PARAM_AGE_RX]
            if k < self.n else math.nan})

    def summary(self) -> dict[str, Any]:
        def ok(v: float) -> float | None:  # None: the link came back before the force was zero
            return float(v) if math.isfinite(v) else None
        st, ev = self.st, self.ev
        n_det = min(int(st[ST_N_DETECTED]), MAX_EVENTS)
        n_zero = min(int(st[ST_N_ZERO]), MAX_EVENTS)
        n_rec = min(int(st[ST_N_RECOVERED]), MAX_EVENTS)
        detected = [float(v) for v in ev[:n_det, EV_DETECTED]]
        zero = [ok(v) for v in ev[:n_zero, EV_ZERO]]
        fades = [None if z is None else 1e3 * (z - d) for d, z in zip(detected, zero,
                                                                     strict=False)]
        fade_ticks = [int(z) - int(d) if z >= 0 else None for d, z in zip(
            ev[:n_zero, EV_DETECTED_TICK], ev[:n_zero, EV_ZERO_TICK], strict=False)]
        extra = {} if self.backend is None else {"backend": self.backend.summary()}
        return {**extra, "side": "operator", "session": self.session,
                "commands_sent": self.sent,
                "ticks_without_session": int(self.st[ST_NO_SESSION]),
                "params_accepted": self.rx.accepted, "params_rejected": self.rx.rejected,
                "render_slewed": {"finger": int(self.side.slewed[0]),
                                  "hand": int(self.side.slewed[1])},
                "link_loss": {"detected_s": detected, "faded_to_zero_s": zero,
                              "recovered_s": [float(v) for v in ev[:n_rec, EV_RECOVERED]],
                              "fade_after_detection_ms": fades,
                              "fade_after_detection_ticks": fade_ticks,
                              "losses_detected": int(st[ST_N_DETECTED])}}


class LiveRobotSide(_Side):
    """The robot, its sensors, filters and estimators; receives commands, sends parameters.
    With ``robot.backend: mujoco`` the robot is the MuJoCo Panda (:attr:`backend`), grasped and
    lifted when the side is built; the simulated robot's sensor bank and tapes serve it."""

    send, receive = "params", "cmd"
    _tick_function = staticmethod(ticks.robot_tick)
    _run_function = staticmethod(ticks.robot_run)

    def __init__(self, sc: Scenario, n_ticks: int, view: Any = None) -> None:
        super().__init__(sc, n_ticks, KIND_COMMAND, view)
        self.side = build_robot_side(sc)
        self.robot = build_sim_robot(sc)
        self.tapes = Tapes(sc, robot=self.robot)
        self.meas = np.zeros(N_RMEAS)
        self.held = self.side.control.held
        self.ro = self.side.ro
        self.finger: Any = None  # a ROS 2 topic as the finger force (mmtele.ros2.source)
        kind = robot_kind(sc)
        if not kind.compiled:  # a robot outside compiled code: MuJoCo's, a Franka
            assert kind.live is not None
            self.backend = load(kind.live)(sc, self.robot)
            ff = sc.sensors.finger_force
            if ff.source == "ros2":
                from mmtele.ros2.domain import participant
                from mmtele.ros2.source import TopicSource

                self.finger = TopicSource(participant(sc.ros2.domain_id, sc.ros2.interface),
                                          ff.topic, ff.msgtype, ff.field, ff.scale,
                                          ff.stale_after)
                if self.backend.takes_finger:
                    self.backend.finger = self.finger
            self._listen = Bound(ticks.robot_tick_listen)
            self._control = Bound(robot_control)
            self._finish = Bound(ticks.robot_tick_finish)
            self._push = Bound(ticks.outbox_push)
            self._tick = self._backend_tick  # type: ignore[assignment]

    def _backend_tick(self, k: int, now: float, wall: float, wr: Wire, side: Any, robot: Any,
                      meas: NDArray[np.float64], rec: NDArray[np.float64]) -> int:
        """:func:`~mmtele.runtime.ticks.robot_tick` on :attr:`backend`: the two compiled halves
        around its read and write, and its truth into the record."""
        be = self.backend
        self._listen(k, now, wall, wr, side.control)
        be.read(k, meas)
        self._control(side.control, meas)
        be.write(k, side.control.cmd, meas)
        if self.finger is not None and not be.takes_finger:
            meas[int(RobotMeasurement.SENSORS) + S_F1] = self.finger.sample()
        n_out = int(self._finish(k, now, wall, wr, side, meas, rec))
        be.record_truth(rec, k % rec.shape[0])
        return n_out

    _started = False

    def prepare(self) -> None:
        """Start the backend (a Franka robot: its processes up and controlling, or a one-line
        :class:`~mmtele.seam.BackendError`) before the side's clock starts."""
        if self.backend is not None and not self._started:
            self.backend.start()
            self._started = True

    def run(self, io: _LoopIO, clock: TickClock, n_ticks: int) -> int:
        if self.backend is None:
            return super().run(io, clock, n_ticks)
        self.prepare()
        try:
            return super().run(io, clock, n_ticks)
        finally:
            self.backend.stop()  # the arm to rest: also after an error

    @property
    def y(self) -> NDArray[np.float64]:
        """The newest sensor samples (N_SENSOR,)."""
        s = int(RobotMeasurement.SENSORS)
        return self.meas[s:s + len(self.robot.u)]

    def _args(self) -> tuple[Any, ...]:
        return (self.side, self.robot, self.meas, self.rec)

    @property
    def seq(self) -> int:
        """Parameter packets sent (the newest one's sequence number)."""
        return int(self.side.send.tx.seq[0])

    @property
    def longest_hold(self) -> float:
        return float(self.st[ST_LONGEST_HOLD])

    def publish(self, k: int) -> None:
        y, ro = self.y, self.ro
        self.view.publish({
            "t": self._t(k), "finger_force_N": y[S_F1],
            "wrist_force_x_N": y[S_F_WRIST], "wrist_force_y_N": y[S_F_WRIST + 1],
            "wrist_force_z_N": y[S_F_WRIST + 2], "width_m": y[S_W],
            "K": ro[RobotOut.K], "B": ro[RobotOut.B], "n": ro[RobotOut.N_EXP],
            "m": ro[RobotOut.M], "K_std": ro[RobotOut.STD_K], "n_std": ro[RobotOut.STD_N],
            "m_std": ro[RobotOut.STD_M], "flex_flags": ro[RobotOut.FLEX_FLAGS],
            "inert_flags": ro[RobotOut.INERT_FLAGS]})

    def summary(self) -> dict[str, Any]:
        safe = self.side.control.safe
        ref = self.side.control.ref
        extra: dict[str, Any] = {}
        if self.backend is not None:
            extra["backend"] = self.backend.summary()
        if self.finger is not None:
            extra["finger_force_topic"] = self.finger.summary()
        return {**extra, "side": "robot", "session": self.session,
                "params_sent": int(self.st[ST_SENT]),
                "commands_accepted": self.rx.accepted, "commands_rejected": self.rx.rejected,
                "longest_hold_without_commands_s": self.longest_hold,
                "samples_rejected": samples_rejected(self.side.gate),
                "safety": {"reflex_at_s": None if math.isnan(safe[SAFE_REFLEX_T])
                           else float(safe[SAFE_REFLEX_T]),
                           "operator_lost": bool(safe[SAFE_LOST]),
                           **safety_summary(safe),
                           "reference_m": [float(v) for v in ref[:3]]},
                "final": {"K": float(self.ro[RobotOut.K]), "B": float(self.ro[RobotOut.B]),
                          "n": float(self.ro[RobotOut.N_EXP]),
                          "m": float(self.ro[RobotOut.M])}}


JOURNAL_BLOCK = 100  # ticks between the journal's appends (86 kB each)
LIVE_RING = 1 << 13  # rows of a live side's record ring (8 s at 1 kHz, 7 MB)


class _LoopIO:
    """What a side's compiled loop leaves compiled code for, every ``IO_EVERY`` ticks: the live
    view, the journal, a request to stop. Frames need none of it: they arrive in the side's
    inbox and leave through its outbox, both rings the link's threads serve."""

    def __init__(self, side: _Side, clock: TickClock, stop: Any, journal: Any) -> None:
        self.side, self.clock, self.stop, self.journal = side, clock, stop, journal
        self.done = 0  # rows handed to the journal
        self.filled = min(PIECE, side.n)  # ticks the tapes hold (Tapes fills a piece at first)
        self.last_view = -(1 << 62)
        self.last_ros2 = -(1 << 62)

    def between(self, k: int) -> int:
        side = self.side
        if side.view is not None and k - 1 - self.last_view >= side.view.period:
            side.publish(k - 1)  # the newest tick: what the side's arrays hold now
            self.last_view = k - 1
        ros2 = side.ros2
        if ros2 is not None and k - 1 - self.last_ros2 >= ros2.period:
            ros2.publish(k - 1, side.rows(k - 1, k)[0])
            self.last_ros2 = k - 1
        if self.journal is not None and k - self.done >= JOURNAL_BLOCK:
            self.journal.append(side.rows(self.done, k))
            self.done = min(k, side.n)
        if k + PIECE // 2 > self.filled:  # the tapes, a piece ahead of the ticks
            self.filled = min(k + PIECE, side.n)  # every two seconds or so, 0.3 ms
            side.tapes.fill(k, self.filled)
        return 0 if self.stop is not None and self.stop() else 1

    def finish(self) -> None:
        if self.journal is not None:
            end = min(self.clock.n, self.side.n)
            self.journal.append(self.side.rows(self.done, end))
            self.done = end


def pair(op: LiveOperatorSide, robot: LiveRobotSide,
         session: int = 1) -> tuple[LiveOperatorSide, LiveRobotSide]:
    """Two sides in one process that agree ``session`` without a handshake (same clock: no
    offset), for lockstep runs, tests and benchmarks."""
    op.agree(session)
    robot.agree(session)
    return op, robot


def warm_up(sc: Scenario) -> None:
    """Load (or compile, the first time) every compiled step and loop both sides call, so a
    side's clock never waits for the compiler. On the simulated robot, whatever the scenario's
    backend: the halves a MuJoCo robot side calls are loaded on it too."""
    sim = sc.model_copy(update={
        "robot": sc.robot.model_copy(update={"backend": SIMULATED_ROBOT}),
        "operator_side": sc.operator_side.model_copy(update={
            "device": sc.operator_side.device.model_copy(update={"backend": SIMULATED_DEVICE})})})
    op, robot = pair(LiveOperatorSide(sim, 1), LiveRobotSide(sim, 1))
    for side in (op, robot):
        side.tick(0, time.perf_counter(), [])
        run_side(side, None, 1)
    now = time.perf_counter()
    if not robot_kind(sc).compiled:
        wr = robot.wire
        ticks.robot_tick_listen(1, now, time.time(), wr, robot.side.control)
        robot_control(robot.side.control, robot.meas)
        ticks.robot_tick_finish(1, now, time.time(), wr, robot.side, robot.meas, robot.rec)
        ticks.outbox_push(wr, 0)
    if not device_kind(sc).compiled:
        wr = op.wire
        age = ticks.operator_tick_render(1, now, time.time(), wr, op.side)
        ticks.operator_tick_finish(1, now, wr, op.ev, op.side, age, op.rec)
        ticks.outbox_push(wr, 0)


def run_side(side: LiveOperatorSide | LiveRobotSide, link: Any, n_ticks: int,
             stop: Any = None, start_at: float | None = None, journal: Any = None,
             loop_cpus: list[int] | None = None, send: Any = None) -> TickClock:
    """Run ``side`` for ``n_ticks`` at the scenario's rate over ``link`` (a ZenohLink, or any
    object with ``attach(name, outbox)`` whose inbox for the side's frames is ``side.inbox``;
    None: no link), from the wall-clock time ``start_at`` if given; ``stop()`` returning True
    ends it within ``IO_EVERY`` ticks. With a ``journal``
    (:class:`~mmtele.analysis.timeseries.Journal`) the record is appended to it every
    ``JOURNAL_BLOCK`` ticks, outside the ticks' measured cost. With ``loop_cpus`` the loop's
    thread runs on those CPUs only, once the link's threads are started (they keep theirs).
    ``send``: what the link's sending thread hands each frame to (a guard's ``send``, which
    tags it; None: the link's publisher). The loop never sends itself: a send can block for
    seconds (:class:`~mmtele.runtime.transport.OutboxSender`), and the loop must keep its
    clock. Returns the clock."""
    if link is not None:
        link.attach(side.send, side.outbox, send)
    if loop_cpus:
        os.sched_setaffinity(0, set(loop_cpus))  # pid 0: this thread alone
    clock = TickClock(side.sc.dt, n_ticks)
    if start_at is not None and start_at - time.time() > 1.2:  # while waiting for the start:
        clock.pauses = host_pauses(1.0)  # how much of the loop's CPU the machine takes
    io = _LoopIO(side, clock, stop, journal)
    if isinstance(side, LiveRobotSide):
        side.prepare()  # a robot that takes seconds to start, before the clock runs
    clock.start(start_at)
    cpu0 = time.thread_time()
    side.run(io, clock, n_ticks)
    clock.thread_cpu_s = time.thread_time() - cpu0
    return clock


def record_rows(side: LiveOperatorSide | LiveRobotSide, ticks: int) -> NDArray[np.float64]:
    """The rows the side recorded, if its ring still holds them all (a run of up to
    ``LIVE_RING`` ticks; a longer one is in its journal)."""
    return side.rows(0, min(ticks, side.n))
