"""The general path: both sides against any backends, one tick at a time from Python.

The fused loop of :mod:`mmtele.simulation.loop` is compiled against the simulated backends. This
path runs the same steps, in the same order (the rows of :data:`~mmtele.simulation.loop.WIRING`),
against any object that speaks the seam (:class:`~mmtele.seam.RobotBackend`,
:class:`~mmtele.seam.DeviceBackend`): a MuJoCo model, a driver for a real arm or device,
or the simulated backends themselves, with which it computes the fused loop's record to the bit
(``tests/test_general.py``). Each step is called through :class:`~mmtele.fastcall.Bound`,
so a tick costs one compiled call per row, not a type dispatch over the bundles.

Columns: the robot side's and the operator side's as always; a simulated backend's truth through
its own writer, and for any other backend what the sides saw of it (the command followed, the
device's state as read).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import NDArray

from mmtele.backends.sim_device import SimDeviceBackend
from mmtele.backends.sim_robot import SimRobotBackend
from mmtele.channel.network import link_send
from mmtele.channel.packets import KIND_COMMAND, CommandPacket, ParamPacket
from mmtele.channel.receiver import RX_ACCEPTED, packet_age
from mmtele.fastcall import Bound
from mmtele.operator.side import command_packet, operator_step
from mmtele.record import Col
from mmtele.robot.side import robot_control, robot_listen, robot_side_finish
from mmtele.seam import (
    N_RMEAS,
    N_SENSOR,
    DeviceBackend,
    RobotBackend,
    RobotMeasurement,
)
from mmtele.simulation.builder import Simulation
from mmtele.simulation.loop import receive
from mmtele.simulation.recorders import (
    record_device_state,
    record_operator_tick,
    record_robot_tick,
    record_sim_device,
    record_sim_robot,
)
from mmtele.simulation.tapes import PIECE

_S = int(RobotMeasurement.SENSORS)


class GeneralRun:
    """A built simulation's sides and channel, run against ``robot`` and ``device`` (the
    simulation's own backends if None)."""

    def __init__(self, sim: Simulation, robot: RobotBackend | None = None,
                 device: DeviceBackend | None = None) -> None:
        self.sim = sim
        self.robot = robot if robot is not None else SimRobotBackend(sim.robot)
        self.device = device if device is not None else SimDeviceBackend(sim.device)
        self.meas = np.zeros(N_RMEAS)
        self.k = 0
        self._filled = 0
        self.after_tick: Callable[[int], None] | None = None  # e.g. a backend's pictures
        steps: tuple[Any, ...] = (
            command_packet, link_send, receive, robot_listen, robot_control, robot_side_finish,
            packet_age, operator_step, record_robot_tick, record_operator_tick,
            record_sim_robot, record_sim_device, record_device_state)
        self._steps = {f.py_func.__name__: Bound(f) for f in steps}

    def tick(self) -> None:
        """Tick ``self.k``, then advance it."""
        s, sim, k = self._steps, self.sim, self.k
        rs, op, ch = sim.robot_side, sim.operator_side, sim.channel
        meas, rec = self.meas, sim.record
        ctl, snd = rs.control, rs.send
        t = k * op.cfg.h
        if k >= self._filled:  # the tapes, a piece ahead
            self._filled = min(k + PIECE, sim.n_ticks)
            sim.tapes.fill(k, self._filled)
        if isinstance(self.robot, SimRobotBackend) and sim.apply_changes(k):
            self.robot.be = sim.robot  # the object's step change, as the fused loop has it
        self.device.read(k, op.ds)
        s["command_packet"](op, k, t, ch.cmd_tx)
        s["link_send"](k, ch.cmd_tx, ch.fwd_p, ch.fwd)
        taken = s["receive"](k, t, ch.fwd, ch.rx_cmd, KIND_COMMAND, ch.cmd_rx, ctl.held)
        s["robot_listen"](ctl, taken, t)
        self.robot.read(k, meas)
        s["robot_control"](ctl, meas)
        self.robot.write(k, ctl.cmd, meas)
        sent = s["robot_side_finish"](k, meas[_S:_S + N_SENSOR], ctl, snd, rs.cfg, rs.gate,
                                      rs.filters, rs.est, rs.ro, t, ch.par_tx, True)
        if sent:
            s["link_send"](k, ch.par_tx, ch.bwd_p, ch.bwd)
        if s["receive"](k, t, ch.bwd, ch.rx_par, ch.kind_back, ch.par_rx, op.params):
            op.have[0] = 1
        have = op.have[0] == 1
        age = s["packet_age"](t, op.params[ParamPacket.STAMP]) if have else math.inf
        gain = s["operator_step"](op, age)
        self.device.write(k, op.force)

        r = k - sim.row0  # the record's row: the tick, or its place in a streamed piece
        rec[r, Col.T] = t
        s["record_robot_tick"](rec, r, meas[_S:_S + N_SENSOR], rs.ro, ctl.cmd,
                               ctl.held[CommandPacket.SEQ] if ch.rx_cmd.i[RX_ACCEPTED] > 0
                               else math.nan, ch.par_tx[ParamPacket.SEQ] if sent else math.nan)
        if isinstance(self.robot, SimRobotBackend):
            s["record_sim_robot"](rec, r, self.robot.be)
        else:
            self.robot.record_truth(rec, r)  # what a backend knows (MuJoCo's object)
        s["record_operator_tick"](rec, r, op, age, gain, ch.cmd_tx[CommandPacket.SEQ],
                                  op.params[ParamPacket.SEQ] if have else math.nan)
        if isinstance(self.device, SimDeviceBackend):
            s["record_sim_device"](rec, r, k, self.device.be)
        else:
            s["record_device_state"](rec, r, op.ds)
        if self.after_tick is not None:
            self.after_tick(k)
        self.k = k + 1

    def run(self, n_ticks: int | None = None) -> NDArray[np.float64]:
        """Run ``n_ticks`` (all that are left if None) into a record kept whole; returns it."""
        if not self.sim.keep:
            raise ValueError("run() needs a simulation built with keep=True; stream with "
                             "run_streaming()")
        end = self.sim.n_ticks if n_ticks is None else min(self.k + n_ticks, self.sim.n_ticks)
        while self.k < end:
            self.tick()
        return self.sim.record

    def run_streaming(self, progress: Callable[[int], None] | None = None,
                      sink: Callable[[NDArray[np.float64]], None] | None = None) -> float:
        """Run to the end a piece at a time: each piece's rows to ``sink`` as it is made (the
        simulation's buffer holds one piece), ``progress(ticks)`` after each; returns the
        wall time [s]."""
        sim = self.sim
        t0 = time.perf_counter()
        while self.k < sim.n_ticks:
            k0 = self.k
            k1 = min(k0 + sim.record.shape[0], sim.n_ticks)
            sim.row0 = k0
            sim.record[:] = np.nan
            while self.k < k1:
                self.tick()
            if sink is not None:
                sink(sim.record[:k1 - k0])
            if progress is not None:
                progress(k1 - k0)
        return time.perf_counter() - t0
