"""The operator side and the robot side as processes of their own, on the simulation's blocks.

Each side is built from a scenario by :func:`mmtele.experiment.build`, exactly as a simulated run
is, and each tick calls the same compiled steps the simulation's loop calls
(:func:`~mmtele.experiment.loop.operator_step`, :func:`~mmtele.experiment.loop.robot_step`, the
packet and record functions): no model, estimator or rendering is implemented twice. What
differs is around them: packets go out as :mod:`~mmtele.runtime.wire` frames over a real link,
arrive when they arrive, and the loop keeps wall-clock time with a :class:`TickClock`.

Timestamps on the wire are the sender's ``time.time()``, so the receivers' age rule needs the
two machines' clocks in step (chrony or PTP; on one machine they are). Link loss is judged by the
local clock alone: the operator side fades out when no parameters have *arrived* for
``link_timeout``, and the robot side, which holds its last command whatever happens, reports how
long it held.
"""

from __future__ import annotations

import math
import secrets
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from mmtele.channel.packets import CommandPacket, ParamPacket
from mmtele.estimation.pipeline import N_OUT, N_SENSOR, S_F1, S_F_WRIST, S_W, RobotOut
from mmtele.experiment import build
from mmtele.experiment.loop import (
    N_TRUTH,
    command_packet,
    operator_step,
    param_packet,
    record_operator_side,
    record_robot_side,
    record_robot_truth,
    robot_step,
)
from mmtele.experiment.record import N_COLUMNS, Col
from mmtele.master.local_models import Render
from mmtele.runtime.clock import TickClock
from mmtele.runtime.fastcall import Bound
from mmtele.runtime.wire import KIND_COMMAND, KIND_PARAMS, Receiver, encode
from mmtele.scenario import Scenario


@dataclass
class LinkLoss:
    """When the operator side lost and regained the robot side [s, from its start]."""

    detected: list[float] = field(default_factory=list)
    faded_to_zero: list[float] = field(default_factory=list)
    recovered: list[float] = field(default_factory=list)
    detected_tick: list[int] = field(default_factory=list)
    zero_tick: list[int] = field(default_factory=list)  # -1: back before the force was zero


class _Side:
    """What both sides hold: the scenario's blocks, a record of ``n_ticks`` rows, a receiver for
    the other side's frames, a session of its own, and an optional live view."""

    def __init__(self, sc: Scenario, n_ticks: int, receive_kind: int, view: Any) -> None:
        if sc.master.architecture != "mmt":
            raise ValueError("the live runtime runs model-mediated teleoperation only")
        self.sc = sc
        self.sim = build(sc)
        self.n = n_ticks
        self.view = view
        self.rec = np.full((n_ticks, N_COLUMNS), np.nan)
        self.rx = Receiver(receive_kind, max_age=sc.channel.max_age)
        self.session = secrets.randbits(32)
        self.last_arrival = -math.inf
        self._t_start = 0.0
        # the compiled steps, bound to this side's objects on their first call (fastcall)
        self._operator_step = Bound(operator_step)
        self._record_operator_side = Bound(record_operator_side)
        self._command_packet = Bound(command_packet)
        self._robot_step = Bound(robot_step)
        self._record_robot_side = Bound(record_robot_side)
        self._record_robot_truth = Bound(record_robot_truth)
        self._param_packet = Bound(param_packet)

    def _receive(self, k: int, now: float, frames: list[tuple[float, bytes]],
                 into: NDArray[np.float64]) -> bool:
        """Start the tick: take the newest good frame into ``into``; True if one was taken."""
        if k == 0:
            self._t_start = now
        wall = time.time()
        taken = False
        for arrival, data in frames:
            f = self.rx.accept(data, wall)
            if f is not None:
                into[:] = f.row[:into.shape[0]]
                self.last_arrival = arrival
                taken = True
        return taken


class OperatorSide(_Side):
    """The device, its local models and the rendering; sends commands, receives parameters."""

    send, receive = "cmd", "params"

    def __init__(self, sc: Scenario, n_ticks: int, view: Any = None) -> None:
        super().__init__(sc, n_ticks, KIND_PARAMS, view)
        self.params = np.zeros(int(ParamPacket.N_FIELDS))
        self.have = False
        self.cmd = np.zeros(int(CommandPacket.N_FIELDS))
        self.rend = np.zeros(int(Render.N_OUT))
        self.a_m = np.zeros(3)
        self.loss = LinkLoss()
        self._lost = False
        self.sent = 0

    def tick(self, k: int, now: float, frames: list[tuple[float, bytes]]) -> bytes:
        """One tick at local time ``now`` [s, perf_counter] with the frames that arrived;
        returns the command frame to send."""
        s = self.sim
        if self._receive(k, now, frames, self.params):
            self.have = True
        wall = time.time()
        age = now - self.last_arrival if self.have else math.inf
        j = min(k, s.script.p.shape[0] - 1)  # past the script's end the operator holds still
        sp = s.script
        gain = self._operator_step(s.cfg, s.dev, self.params, self.have, age, sp.p[j], sp.v[j],
                             sp.w[j], sp.wdot[j], sp.a[j], s.est.g_W, s.rp, s.hp, s.ap, s.ast,
                             s.link.fade, s.link.po_energy, s.cfg.h, self.rend, self.a_m)
        self._watch(k, now, age, gain)
        if k < self.n:
            self.rec[k, Col.T] = now - self._t_start  # when the tick ran, from the side's start
            self._record_operator_side(self.rec, k, s.cfg.hand_mode, s.dev, sp.p[j], sp.v[j],
                                 sp.w[j], sp.wdot[j], self.params, self.have, age, self.rend,
                                 gain, s.link.po_energy, self.a_m, s.ast)
        if self.view is not None and self.view.due(k):
            r, p = self.rend, self.params
            self.view.publish({
                "t": now - self._t_start, "finger_force_N": r[Render.F_FINGER],
                "hand_force_x_N": r[Render.F_HAND], "hand_force_y_N": r[Render.F_HAND + 1],
                "hand_force_z_N": r[Render.F_HAND + 2], "fade": gain,
                "K": p[ParamPacket.K] if self.have else math.nan,
                "B": p[ParamPacket.B] if self.have else math.nan,
                "n": p[ParamPacket.N_EXP] if self.have else math.nan,
                "m": p[ParamPacket.M] if self.have else math.nan, "param_age_s": age})
        self._command_packet(s.cfg, s.dev, sp.p[j], sp.v[j], sp.w[j], sp.wdot[j], s.ast, s.ap, k,
                       wall, self.cmd)
        self.sent += 1
        return encode(KIND_COMMAND, self.session, self.cmd)

    def _watch(self, k: int, now: float, age: float, gain: float) -> None:
        t = now - self._t_start
        lost = self.have and age > self.sc.link_timeout
        if lost and not self._lost:
            self.loss.detected.append(t)
            self.loss.detected_tick.append(k)
        if self._lost and not lost:
            self.loss.recovered.append(t)
            if len(self.loss.faded_to_zero) < len(self.loss.detected):
                self.loss.faded_to_zero.append(math.nan)  # back before the force reached zero
                self.loss.zero_tick.append(-1)
        if lost and gain == 0.0 and len(self.loss.faded_to_zero) < len(self.loss.detected):
            self.loss.faded_to_zero.append(t)
            self.loss.zero_tick.append(k)
        self._lost = lost

    def summary(self) -> dict[str, Any]:
        def ok(v: float) -> float | None:  # None: the link came back before the force was zero
            return v if math.isfinite(v) else None
        fades = [ok(1e3 * (z - d)) for d, z in zip(self.loss.detected, self.loss.faded_to_zero,
                                                 strict=False)]
        return {"side": "operator", "session": self.session, "commands_sent": self.sent,
                "params_accepted": self.rx.accepted, "params_rejected": self.rx.rejected,
                "link_loss": {"detected_s": self.loss.detected,
                              "faded_to_zero_s": [ok(v) for v in self.loss.faded_to_zero],
                              "recovered_s": self.loss.recovered,
                              "fade_after_detection_ms": fades,
                              "fade_after_detection_ticks": [
                                  z - d if z >= 0 else None for d, z in zip(
                                      self.loss.detected_tick, self.loss.zero_tick,
                                      strict=False)]}}


class RobotSide(_Side):
    """The robot, its sensors, filters and estimators; receives commands, sends parameters."""

    send, receive = "params", "cmd"

    def __init__(self, sc: Scenario, n_ticks: int, view: Any = None) -> None:
        super().__init__(sc, n_ticks, KIND_COMMAND, view)
        self.held = self.sim.link.cmd_held
        self.u = np.zeros(N_SENSOR)
        self.truth = np.zeros(N_TRUTH)
        self.y = np.zeros(N_SENSOR)
        self.ro = np.zeros(N_OUT)
        self.p_cmd = np.zeros(3)
        self.v_cmd = np.zeros(3)
        self.par = np.zeros(int(ParamPacket.N_FIELDS))
        self.seq = 0
        self.held_since: float | None = None
        self.longest_hold = 0.0

    def tick(self, k: int, now: float, frames: list[tuple[float, bytes]]) -> bytes | None:
        """One tick; returns a parameter frame when one is due."""
        s = self.sim
        self._receive(k, now, frames, self.held)
        wall = time.time()
        silent = now - self.last_arrival > self.sc.link_timeout
        if silent and self.rx.accepted:
            self.held_since = now if self.held_since is None else self.held_since
            self.longest_hold = max(self.longest_hold, now - self.held_since)
        else:
            self.held_since = None
        # the held command stays: the arm holds its pose and the gripper its width
        w_cmd = self._robot_step(k, s.cfg.arch, s.ast, self.held, s.ap, s.x, s.pp, s.sensors,
                           s.cfg.h, s.rcfg, s.gate, s.filters, s.est, self.u, self.truth, self.y,
                           self.ro, self.p_cmd, self.v_cmd)
        if k < self.n:
            self.rec[k, Col.T] = now - self._t_start  # when the tick ran, from the side's start
            self._record_robot_side(self.rec, k, self.y, self.ro)
            self._record_robot_truth(self.rec, k, self.u, self.truth, s.pp, self.p_cmd, w_cmd)
        if self.view is not None and self.view.due(k):
            y, ro = self.y, self.ro
            self.view.publish({
                "t": now - self._t_start, "finger_force_N": y[S_F1],
                "wrist_force_x_N": y[S_F_WRIST], "wrist_force_y_N": y[S_F_WRIST + 1],
                "wrist_force_z_N": y[S_F_WRIST + 2], "width_m": y[S_W],
                "K": ro[RobotOut.K], "B": ro[RobotOut.B], "n": ro[RobotOut.N_EXP],
                "m": ro[RobotOut.M], "K_std": ro[RobotOut.STD_K], "n_std": ro[RobotOut.STD_N],
                "m_std": ro[RobotOut.STD_M], "flex_flags": ro[RobotOut.FLEX_FLAGS],
                "inert_flags": ro[RobotOut.INERT_FLAGS]})
        if k % s.cfg.packet_period == 0:
            self.seq += 1
            self._param_packet(self.ro, self.seq, wall, self.par)
            return encode(KIND_PARAMS, self.session, self.par)
        return None

    def summary(self) -> dict[str, Any]:
        return {"side": "robot", "session": self.session, "params_sent": self.seq,
                "commands_accepted": self.rx.accepted, "commands_rejected": self.rx.rejected,
                "longest_hold_without_commands_s": self.longest_hold,
                "final": {"K": float(self.ro[RobotOut.K]), "B": float(self.ro[RobotOut.B]),
                          "n": float(self.ro[RobotOut.N_EXP]),
                          "m": float(self.ro[RobotOut.M])}}


def warm_up(sc: Scenario) -> None:
    """Load (or compile, the first time) every compiled step both sides call, so a side's clock
    never waits for the compiler."""
    OperatorSide(sc, 1).tick(0, time.perf_counter(), [])
    RobotSide(sc, 1).tick(0, time.perf_counter(), [])


JOURNAL_BLOCK = 100  # ticks between the journal's appends (86 kB each)


def run_side(side: OperatorSide | RobotSide, link: Any, n_ticks: int,
             stop: Any = None, start_at: float | None = None, journal: Any = None) -> TickClock:
    """Run ``side`` for ``n_ticks`` at the scenario's rate over ``link`` (a ZenohLink), from the
    wall-clock time ``start_at`` if given; ``stop()`` returning True ends it early. With a
    ``journal`` (:class:`~mmtele.analysis.timeseries.Journal`) the record is appended to it every
    ``JOURNAL_BLOCK`` ticks, outside the ticks' measured cost. Returns the clock."""
    h = side.sc.dt
    clock = TickClock(h, n_ticks)
    clock.start(start_at)
    done = 0
    for k in range(n_ticks):
        now = clock.wait()
        clock.begin()
        out = side.tick(k, now, link.drain(side.receive))
        if out is not None:
            link.put(side.send, out)
        clock.end()
        if journal is not None and (k + 1) % JOURNAL_BLOCK == 0:
            journal.append(side.rec[done:k + 1])
            done = k + 1
        if stop is not None and stop():
            break
    if journal is not None:
        journal.append(side.rec[done:min(clock.n, side.n)])
    return clock


def record_rows(side: OperatorSide | RobotSide, ticks: int) -> NDArray[np.float64]:
    """The rows the side recorded."""
    return side.rec[:min(ticks, side.n)]
