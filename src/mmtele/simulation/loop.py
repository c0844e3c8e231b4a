"""The tick loop of a simulated run: the blocks wired in one place, as a table.

:data:`WIRING` is the loop's wiring table (python-control's ``interconnect`` lists its connections
the same way): one row per call of a tick, in signal order, naming the block, its step function,
and the ports it reads and writes. :func:`run_ticks` is that table written out, one call per row
(``tests/test_wiring.py`` checks that its calls are the table's, in the table's order). Each
side's tick is the same few steps on every path: the robot side's listen, control and finish
(:func:`~mmtele.robot.side.robot_side_finish`, on its bundle's parts, unpacked once per call)
around its backend's read and write, the operator side's command packet and step around its
device's, and one writer per side (:func:`~mmtele.simulation.recorders.record_robot_tick`,
:func:`~mmtele.simulation.recorders.record_operator_tick`); the general path and the live tick
call the same ones. Each
block is a bundle of parameters and state (:class:`~mmtele.robot.side.RobotSide`,
:class:`~mmtele.operator.side.OperatorSide`, the two simulated backends, :class:`SimChannel`), so
the loop takes a handful of bundles, not their arrays. It takes the robot side's bundle apart once
per call and hands each step the part it needs: numba reference-counts every array of a bundle
on each call that receives one (measured: handing each per-tick step the whole robot side cost
0.8 us a tick for its fifty estimator arrays).

The loop is compiled with numba as a whole so a 150 s run at 1 kHz takes about a second
(``benchmarks/run.py`` reports the multiple of real time). It is the fast path of the simulator; a
live side calls the same step functions one tick at a time (:mod:`mmtele.runtime.ticks`), and the
two give the same record to the bit (``tests/test_sides.py``). A run can stop after any tick and go
on with the same result to the bit (the CLI does that for its progress bar).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit
from numpy.typing import NDArray

from mmtele.backends.sim_device import SimDevice, sim_device_read, sim_device_write
from mmtele.backends.sim_robot import SimRobot, sim_robot_read, sim_robot_write
from mmtele.channel.network import LinkParams, LinkState, link_pop, link_send
from mmtele.channel.packets import KIND_COMMAND, CommandPacket, ParamPacket
from mmtele.channel.receiver import RX_ACCEPTED, RxState, packet_age, rx_take
from mmtele.operator.side import OperatorSide, command_packet, operator_step
from mmtele.record import Col
from mmtele.robot.side import RobotSide, robot_control, robot_listen, robot_side_finish
from mmtele.seam import N_SENSOR, RobotMeasurement
from mmtele.simulation.recorders import (
    record_operator_tick,
    record_robot_tick,
    record_sim_device,
    record_sim_robot,
)

WIRING: tuple[tuple[str, str, str, str], ...] = (
    # (block, step, reads, writes)
    ("device", "sim_device_read", "script or hand", "operator.ds"),
    ("operator side", "command_packet", "operator.ds", "channel.cmd_tx"),
    ("channel forward", "link_send", "channel.cmd_tx", "channel.fwd"),
    ("channel forward", "receive", "channel.fwd", "robot.held"),
    ("robot side", "robot_listen", "robot.held taken", "robot.safe"),
    ("robot", "sim_robot_read", "plant state", "meas[state]"),
    ("robot side", "robot_control", "robot.held, meas[state]", "robot.cmd"),
    ("robot", "sim_robot_write", "robot.cmd", "plant state, meas[sensors]"),
    ("robot side", "robot_side_finish", "meas[sensors]", "robot.ro, channel.par_tx"),
    ("channel backward", "link_send", "channel.par_tx", "channel.bwd"),
    ("channel backward", "receive", "channel.bwd", "operator.params"),
    ("channel backward", "packet_age", "operator.params", "age"),
    ("operator side", "operator_step", "operator.ds, operator.params, age", "operator.force"),
    ("device", "sim_device_write", "operator.force", "script or hand"),
)
"""The loop's connections, one row per call in :func:`run_ticks`, in order."""

_SENSORS = int(RobotMeasurement.SENSORS)
_SENSORS_END = _SENSORS + N_SENSOR


class SimChannel(NamedTuple):
    """Both directions of the simulated channel and the two receivers."""

    fwd: LinkState  # operator to robot: command packets
    bwd: LinkState  # robot to operator: parameter (or force) packets
    fwd_p: LinkParams
    bwd_p: LinkParams
    rx_cmd: RxState  # the robot side's receiver
    rx_par: RxState  # the operator side's receiver
    kind_back: int  # the kind of packet going back: parameters, or forces for the baselines
    cmd_tx: NDArray[np.float64]  # scratch rows: the command sent, a command arriving,
    cmd_rx: NDArray[np.float64]
    par_tx: NDArray[np.float64]  # the packet sent back, one arriving
    par_rx: NDArray[np.float64]


@njit(cache=True, inline="always")
def receive(k: int, t: float, link: LinkState, rx: RxState, kind: int,
            scratch: NDArray[np.float64], into: NDArray[np.float64]) -> bool:
    """Every packet due at tick ``k`` (time ``t`` [s]) through the receiver's rule; the newest
    taken goes into ``into``. True if one was taken."""
    taken = False
    while link_pop(k, link, scratch):
        if rx_take(rx, kind, scratch, t):
            into[:] = scratch
            taken = True
    return taken


@njit(cache=True)
def run_ticks(k0: int, k1: int, rs: RobotSide, robot: SimRobot, op: OperatorSide,
              dev: SimDevice, ch: SimChannel, meas: NDArray[np.float64],
              rec: NDArray[np.float64], row0: int) -> None:
    """Run ticks ``k0`` to ``k1 - 1``, writing tick ``k``'s record into row ``k - row0`` of
    ``rec``; ``meas`` is the robot backend's measurement row."""
    h = op.cfg.h
    # the robot side's processing state, taken out of its bundle once per call: numba copies and
    # reference-counts every array of a nested bundle each time it is taken apart, and the
    # estimators' state has some fifty (measured: 0.8 us a tick, a quarter of the processing)
    ctl, snd, cfg, gate, filters, est, ro = (rs.control, rs.send, rs.cfg, rs.gate, rs.filters,
                                             rs.est, rs.ro)
    for k in range(k0, k1):
        t = k * h
        sim_device_read(k, dev, op.ds)
        command_packet(op, k, t, ch.cmd_tx)
        link_send(k, ch.cmd_tx, ch.fwd_p, ch.fwd)
        taken = receive(k, t, ch.fwd, ch.rx_cmd, KIND_COMMAND, ch.cmd_rx, ctl.held)
        robot_listen(ctl, taken, t)
        sim_robot_read(k, robot, meas)
        robot_control(ctl, meas)
        sim_robot_write(k, robot, ctl.cmd, meas)
        sent = robot_side_finish(k, meas[_SENSORS:_SENSORS_END], ctl, snd, cfg, gate, filters,
                                 est, ro, t, ch.par_tx, True)
        if sent:
            link_send(k, ch.par_tx, ch.bwd_p, ch.bwd)
        if receive(k, t, ch.bwd, ch.rx_par, ch.kind_back, ch.par_rx, op.params):
            op.have[0] = 1
        age = packet_age(t, op.params[ParamPacket.STAMP]) if op.have[0] == 1 else np.inf
        gain = operator_step(op, age)
        sim_device_write(k, dev, op.force)

        r = k - row0
        rec[r, Col.T] = t
        record_robot_tick(rec, r, meas[_SENSORS:_SENSORS_END], ro, ctl.cmd,
                          ctl.held[CommandPacket.SEQ] if ch.rx_cmd.i[RX_ACCEPTED] > 0
                          else np.nan, ch.par_tx[ParamPacket.SEQ] if sent else np.nan)
        record_sim_robot(rec, r, robot)
        record_operator_tick(rec, r, op, age, gain, ch.cmd_tx[CommandPacket.SEQ],
                             op.params[ParamPacket.SEQ] if op.have[0] == 1 else np.nan)
        record_sim_device(rec, r, k, dev)
