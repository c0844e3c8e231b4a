"""The robot side: one bundle of parameters and state, and the side's two steps around its backend.

Ports (per tick ``k``):

- in from the channel: the newest command packet taken (``held``, a
  :class:`~mmtele.channel.packets.CommandPacket` row);
- in from the backend: a :class:`~mmtele.seam.RobotMeasurement` row, the robot's state
  first and the tick's sensor samples after the command;
- out to the backend: a :class:`~mmtele.seam.RobotCommand` row (``cmd``);
- out to the channel: a parameter packet (:func:`param_packet`) when the send policy says so
  (:mod:`mmtele.channel.policy`), or, under a classic architecture, a force packet every tick
  (:func:`force_packet`);
- out to the record: the processing's output ``ro`` (layout
  :class:`~mmtele.robot.processing.RobotOut`).

A tick is::

    robot_listen(rs.control, taken, now)  whether a command came, and whether the operator is lost
    <backend reads the robot's state into meas>
    robot_control(rs.control, meas)   target from the held command, then the controller -> cmd
    <backend applies the command, samples its sensors into meas>
    robot_side_finish(k, y, ...)      gate, filters, both estimators -> rs.ro; a packet back,
                                      if one is due

The simulation's fused loop (:mod:`mmtele.simulation.loop`), the general path
(:mod:`mmtele.simulation.general`) and a live robot side (:mod:`mmtele.runtime.ticks`) call these
three in this order around their backend's read and write, and record the tick with
:func:`mmtele.simulation.recorders.record_robot_tick`.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit
from numpy.typing import NDArray

from mmtele.baselines.architectures import (
    ARCH_MMT,
    ArchParams,
)
from mmtele.channel.packets import CommandPacket, ForcePacket, ParamPacket
from mmtele.channel.policy import N_WATCHED, SendPolicy, SendState, param_send_due
from mmtele.robot.baselines import robot_command, robot_packet
from mmtele.robot.controller import ControllerParams, controller_step
from mmtele.robot.gate import InputGate
from mmtele.robot.limiter import LimiterParams, limiter_follow, limiter_stop
from mmtele.robot.processing import (
    W_CLEAN,
    Estimators,
    Filters,
    RobotOut,
    RobotTickConfig,
    robot_side_tick,
)
from mmtele.robot.safety import (
    SAFE_HEARD,
    SAFE_LIMITED,
    SAFE_LOST,
    SAFE_REFLEX,
    SAFE_SINCE,
    SAFE_STOPPED,
    SAFE_W,
    ReflexParams,
    grip_guard,
    operator_watch,
    reflex_step,
)
from mmtele.seam import (
    S_F1,
    S_F_WRIST,
    S_P,
    S_V,
    S_W,
    RobotCommand,
    RobotMeasurement,
)


class RobotControl(NamedTuple):
    """The robot side's control: the command it follows, the architecture's robot end, the
    reference limiter and the reflexes (:mod:`mmtele.robot.limiter`, :mod:`mmtele.robot.safety`),
    the controller."""

    ctrl: ControllerParams
    arch: int  # ARCH_MMT, or a classic architecture of mmtele.baselines
    ap: ArchParams
    end: NDArray[np.float64]  # the architecture's robot end (RobotEnd)
    h: float  # step [s]
    held: NDArray[np.float64]  # the command packet followed (CommandPacket row)
    target: NDArray[np.float64]  # (6,) this tick's position [m] and velocity [m/s] target
    cmd: NDArray[np.float64]  # the command to the backend (RobotCommand row)
    lim: LimiterParams
    ref: NDArray[np.float64]  # (REF_N,) the limiter's reference: position [m], velocity [m/s]
    rp: ReflexParams
    safe: NDArray[np.float64]  # the safety state (SAFE_* of mmtele.robot.safety)


class RobotSend(NamedTuple):
    """What the robot side sends back, and when."""

    pol: SendPolicy
    tx: SendState
    watched: NDArray[np.float64]  # (N_WATCHED,) scratch: the values the deadband watches
    contact: int  # the contact model the flexible estimator fits (mmtele.models.contact)


class RobotSide(NamedTuple):
    """Everything the robot side holds: its control, its processing (the arguments of
    :func:`~mmtele.robot.processing.robot_side_tick`) and what it sends back.

    Each step takes the smallest part it needs: numba reference-counts every array of a bundle
    on each call that receives it, so a step called every tick with the whole side would pay for
    the estimators' fifty arrays each time."""

    control: RobotControl
    cfg: RobotTickConfig  # the processing's configuration (filters, estimators)
    gate: InputGate
    filters: Filters
    est: Estimators
    ro: NDArray[np.float64]  # the processing's output (RobotOut row)
    send: RobotSend


@njit(cache=True, inline="always")
def robot_listen(c: RobotControl, taken: bool, now: float) -> bool:
    """Note a command taken at ``now`` [s, the caller's clock]; True while the operator counts as
    lost (no command for the timeout, after one came)."""
    if taken:
        c.safe[SAFE_HEARD] = now
        c.safe[SAFE_SINCE] = 0.0
    else:
        c.safe[SAFE_SINCE] += 1.0
    return operator_watch(c.rp, c.safe, now)


@njit(cache=True, inline="always")
def robot_control(c: RobotControl, meas: NDArray[np.float64]) -> None:
    """The command to the backend, from the held command packet and the robot's state in
    ``meas`` (RobotMeasurement): the architecture's target through the reference limiter (a
    stop while the operator is lost or a reflex holds), then the impedance and the gripper
    servo."""
    p_cmd = c.target[0:3]
    v_cmd = c.target[3:6]
    w_cmd = robot_command(c.arch, c.end, c.held, c.ap, c.h, p_cmd, v_cmd)
    # the same safety for every architecture, so that the delay study compares couplings and
    # not one coupling with its safety against others without theirs
    safe = c.safe
    reflex = reflex_step(c.rp, safe, meas, meas[RobotMeasurement.STAMP])
    if reflex or safe[SAFE_LOST] != 0.0:
        limiter_stop(c.lim, c.h, c.ref, p_cmd, v_cmd)
        safe[SAFE_STOPPED] += 1.0
    elif not limiter_follow(c.lim, c.h, c.ref, p_cmd, v_cmd, p_cmd, v_cmd):
        safe[SAFE_LIMITED] += 1.0
    if safe[SAFE_REFLEX] != 0.0:
        w_cmd = safe[SAFE_W]  # open to the last safe grasp force
    else:  # no closing further while the operator feels less than the object
        w_cmd = grip_guard(c.rp, safe, w_cmd, c.held[CommandPacket.GAIN])
    controller_step(c.ctrl, p_cmd, v_cmd, w_cmd, meas, c.cmd)


@njit(cache=True, inline="always")
def robot_side_finish(k: int, y: NDArray[np.float64], ctl: RobotControl, snd: RobotSend,
                      cfg: RobotTickConfig, gate: InputGate, filters: Filters, est: Estimators,
                      ro: NDArray[np.float64], t: float, tx: NDArray[np.float64],
                      may_send: bool) -> bool:
    """The robot side's tick once its backend has been read and commanded, ``y`` the tick's
    sensor samples: gate, filter and estimate (into ``ro``), then the packet back into ``tx``
    stamped ``t`` when one is due and ``may_send`` (a live side: once a session is agreed).
    Returns whether one went out. The fused loop, the general path and the live tick all end
    a robot tick here, on the side's parts (unpacked once by the fused loop)."""
    robot_side_tick(k, y, cfg, gate, filters, est, ro)
    return may_send and backward_packet(k, snd, ctl, ro, filters.work, t, tx)


@njit(cache=True, inline="always")
def param_due(k: int, snd: RobotSend, ro: NDArray[np.float64]) -> bool:
    """Whether a parameter packet goes out at tick ``k`` with the estimates ``ro``; its sequence
    number is then ``snd.tx.seq[0]``."""
    v = snd.watched
    v[0] = ro[RobotOut.K]
    v[1] = ro[RobotOut.B]
    v[2] = ro[RobotOut.N_EXP]
    v[3] = ro[RobotOut.M]
    v[4] = ro[RobotOut.W0]
    return param_send_due(k, snd.pol, snd.tx, v)


@njit(cache=True, inline="always")
def param_packet(ro: NDArray[np.float64], contact: int, seq: float, t: float,
                 out: NDArray[np.float64]) -> None:
    """The parameter packet ``seq`` stamped ``t`` [s] from the estimates ``ro`` of the contact
    model ``contact``."""
    out[ParamPacket.SEQ] = seq
    out[ParamPacket.STAMP] = t
    out[ParamPacket.K] = ro[RobotOut.K]
    out[ParamPacket.B] = ro[RobotOut.B]
    out[ParamPacket.N_EXP] = ro[RobotOut.N_EXP]
    out[ParamPacket.W0] = ro[RobotOut.W0]
    for i in range(3):
        out[ParamPacket.M + i] = ro[RobotOut.M + i]
    out[ParamPacket.STD_K] = ro[RobotOut.STD_K]
    out[ParamPacket.STD_B] = ro[RobotOut.STD_B]
    out[ParamPacket.STD_N] = ro[RobotOut.STD_N]
    out[ParamPacket.STD_M] = ro[RobotOut.STD_M]
    out[ParamPacket.FLAGS_FLEX] = ro[RobotOut.FLEX_FLAGS]
    out[ParamPacket.FLAGS_INERT] = ro[RobotOut.INERT_FLAGS]
    out[ParamPacket.K_R] = ro[RobotOut.K_R]
    out[ParamPacket.TAU_R] = ro[RobotOut.TAU_R]
    # the model the estimates belong to: the robot side's (select chooses it), else the method's
    out[ParamPacket.CONTACT] = ro[RobotOut.MODEL] if math.isfinite(ro[RobotOut.MODEL]) \
        else contact


@njit(cache=True)
def _finite(v: float, fallback: float) -> float:
    return v if math.isfinite(v) else fallback


@njit(cache=True)
def force_packet(c: RobotControl, ro: NDArray[np.float64], work: NDArray[np.float64],
                 seq: float, t: float, out: NDArray[np.float64]) -> None:
    """The classic architectures' packet ``seq`` stamped ``t`` [s] from the robot side's gated
    measurements in the filters' ``work`` (a sample not yet good reads as zero, or the commanded
    position)."""
    w = work
    fw = np.empty(3)
    pm = np.empty(3)
    vm = np.empty(3)
    for i in range(3):
        fw[i] = _finite(w[W_CLEAN + S_F_WRIST + i], 0.0)
        pm[i] = _finite(w[W_CLEAN + S_P + i], c.cmd[RobotCommand.P + i])
        vm[i] = _finite(w[W_CLEAN + S_V + i], 0.0)
    out[ForcePacket.SEQ] = seq
    out[ForcePacket.STAMP] = t
    robot_packet(c.arch, c.end, _finite(w[W_CLEAN + S_F1], 0.0), fw, pm, vm,
                 _finite(w[W_CLEAN + S_W], 0.0),
                 _finite(-2.0 * ro[RobotOut.XDOT_PEN], 0.0),  # the width's filtered rate
                 c.ap, out)


@njit(cache=True, inline="always")
def backward_packet(k: int, snd: RobotSend, c: RobotControl, ro: NDArray[np.float64],
                    work: NDArray[np.float64], t: float, out: NDArray[np.float64]) -> bool:
    """The packet back to the operator side at tick ``k`` stamped ``t`` [s], into ``out``: a
    parameter packet from the estimates ``ro`` when one is due, or a force packet every tick
    from the gated measurements in ``work`` under a classic architecture; False when none goes
    out. Its sequence number is ``snd.tx.seq[0]``."""
    if c.arch != ARCH_MMT:
        snd.tx.seq[0] += 1
        force_packet(c, ro, work, snd.tx.seq[0], t, out)
        return True
    if param_due(k, snd, ro):
        param_packet(ro, snd.contact, snd.tx.seq[0], t, out)
        return True
    return False


__all__ = ["N_WATCHED", "RobotControl", "RobotSend", "RobotSide", "backward_packet",
           "force_packet", "param_due", "param_packet", "robot_control",
           "robot_listen", "robot_side_finish"]
