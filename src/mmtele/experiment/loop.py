"""The tick loop of a simulated run: every block of DESIGN.md section 2, wired in one place.

One tick ``k`` (time ``t = k h``), in the order the signals flow:

1. operator side: the script's pose and grip go out as a command packet;
2. channel, forward: the packets due now reach the robot side, which holds the newest;
3. robot side: the plant steps under the held command; the sensors sample it;
4. robot side: filters and both estimators, each predicting first (a priori) and then updating
   (:func:`mmtele.estimation.pipeline.robot_side_tick`);
5. channel, backward: a parameter packet every ``packet_period`` ticks; the operator side keeps the
   newest that has arrived;
6. operator side: the local models render finger and hand force;
7. every signal, true and measured, goes into the record row ``k``.

Each step calls the blocks' own compiled step functions; the loop is compiled with numba as a
whole so a 150 s run at 1 kHz takes about a second (``benchmarks/run.py`` reports the multiple of
real time, and the same loop interpreted for comparison). Its state lives in the arrays of the
named tuples below, so a run can stop after any tick and go on (the CLI does that for its
progress bar) with the same result to the bit.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit
from numpy.typing import NDArray

from mmtele.channel.network import (
    RX_ACCEPTED,
    LinkParams,
    LinkState,
    deadband_should_send,
    link_pop,
    link_send,
    rx_accept,
)
from mmtele.channel.packets import CommandPacket, ForcePacket, ParamPacket
from mmtele.estimation.pipeline import (
    N_OUT,
    N_SENSOR,
    S_F1,
    S_F_WRIST,
    S_P,
    S_V,
    S_W,
    W_CLEAN,
    Estimators,
    Filters,
    InputGate,
    RobotOut,
    RobotSideConfig,
    robot_side_tick,
)
from mmtele.experiment.record import Col
from mmtele.master.architectures import (
    ARCH_MMT,
    Arch,
    ArchParams,
    master_account,
    master_command,
    master_render,
    slave_command,
    slave_packet,
)
from mmtele.master.device import Dev, HandParams, hand_device_step, render_coupled
from mmtele.master.local_models import Render, RenderParams, clamp_to_device, render_step
from mmtele.master.safety import fade_step, po_step
from mmtele.sim.plant import PlantParams, Truth, X, plant_step
from mmtele.sim.sensors import sensor_bank_step

N_TRUTH = int(Truth.N_TRUTH)
N_CMD = int(CommandPacket.N_FIELDS)
N_PARAM = int(ParamPacket.N_FIELDS)
assert N_PARAM >= int(ForcePacket.N_FIELDS)  # one backward payload width holds either packet
N_RENDER = int(Render.N_OUT)

# link state counters
L_LAST_CMD_SEQ = 0
L_HAVE_CMD = 1
L_DROPPED_CMD = 2
L_LAST_PARAM_SEQ = 3
L_HAVE_PARAM = 4
L_DROPPED_PARAM = 5
L_PARAM_SEQ_TX = 6
N_LINK = 7


class Script(NamedTuple):
    """The operator's sampled script: ``p``, ``v``, ``a`` (N, 3); ``w``, ``wdot`` (N,)."""

    p: NDArray[np.float64]
    v: NDArray[np.float64]
    a: NDArray[np.float64]
    w: NDArray[np.float64]
    wdot: NDArray[np.float64]


class Link(NamedTuple):
    """Both directions of the channel and the receivers' state."""

    fwd: LinkState
    bwd: LinkState
    fwd_p: LinkParams
    bwd_p: LinkParams
    cmd_held: NDArray[np.float64]  # CommandPacket row the robot side follows
    param_rx: NDArray[np.float64]  # ParamPacket row the operator side renders with
    counters: NDArray[np.int64]  # N_LINK entries
    rx_cmd_last: NDArray[np.float64]  # (1,) newest command sequence accepted
    rx_cmd_counts: NDArray[np.int64]  # (4,) accepted, duplicate, out of order, late
    rx_par_last: NDArray[np.float64]  # (1,)
    rx_par_counts: NDArray[np.int64]  # (4,)
    db_last: NDArray[np.float64]  # (5,) K, B, n, m, w0 as last sent (the deadband's reference)
    db_tick: NDArray[np.int64]  # (1,) when the last parameter packet went out
    fade: NDArray[np.float64]  # (1,) the operator side's link-loss fade state
    po_energy: NDArray[np.float64]  # (2,) passivity observers: hand port, finger port [J]


class Sensors(NamedTuple):
    hist: NDArray[np.float64]
    decim: NDArray[np.int64]
    latency: NDArray[np.int64]
    sigma: NDArray[np.float64]
    bias: NDArray[np.float64]
    resolution: NDArray[np.float64]
    lo: NDArray[np.float64]
    hi: NDArray[np.float64]
    noise: NDArray[np.float64]  # (N, N_SENSOR) unit normal draws
    held: NDArray[np.float64]
    saturated: NDArray[np.int64]


class Config(NamedTuple):
    h: float  # step [s]
    packet_period: int  # ticks between parameter packets
    max_age: float  # packets older than this are late [ticks]
    deadband: float  # Weber fraction of the parameter packets' deadband (0: off)
    keepalive: int  # a parameter packet at least this often with the deadband [ticks]
    link_timeout: float  # parameters older than this fade the forces out [s]
    fade_time: float  # how long the fade takes [s]
    hand_mode: int  # 0: the script is the device (position source); 1: a hand drives it
    arch: int  # ARCH_MMT, or a classic architecture of mmtele.master.architectures


@njit(cache=True)
def record_robot_side(rec: NDArray[np.float64], k: int, y_meas: NDArray[np.float64],
                      ro: NDArray[np.float64]) -> None:
    """Row ``k``'s robot-side columns: the measurements the robot side read and what its filters
    and estimators made of them (also what an offline replay writes, :mod:`mmtele.bag.replay`)."""
    for i in range(3):
        rec[k, Col.P_EE_X_MEAS + i] = y_meas[S_P + i]
        rec[k, Col.V_EE_X_MEAS + i] = y_meas[S_V + i]
        rec[k, Col.F_WRIST_X_MEAS + i] = y_meas[S_F_WRIST + i]
        rec[k, Col.A_EE_X_FILT + i] = ro[RobotOut.A_FILT + i]
        rec[k, Col.F_WRIST_X_FILT + i] = ro[RobotOut.F_WRIST_FILT + i]
        rec[k, Col.F_WRIST_X_HAT + i] = ro[RobotOut.F_WRIST_HAT + i]
        rec[k, Col.M_X_HAT + i] = ro[RobotOut.M + i]
        rec[k, Col.B_WRIST_X_HAT + i] = ro[RobotOut.BIAS + i]
    rec[k, Col.F1_MEAS] = y_meas[S_F1]
    rec[k, Col.W_MEAS] = y_meas[S_W]
    rec[k, Col.F1_FILT] = ro[RobotOut.F1_FILT]
    rec[k, Col.W_FILT] = ro[RobotOut.W_FILT]
    rec[k, Col.X_FILT] = ro[RobotOut.X_PEN]
    rec[k, Col.XDOT_FILT] = ro[RobotOut.XDOT_PEN]
    rec[k, Col.F1_HAT] = ro[RobotOut.F1_HAT]
    rec[k, Col.K_HAT] = ro[RobotOut.K]
    rec[k, Col.B_HAT] = ro[RobotOut.B]
    rec[k, Col.N_HAT] = ro[RobotOut.N_EXP]
    rec[k, Col.W0_HAT] = ro[RobotOut.W0]
    rec[k, Col.K_STD_HAT] = ro[RobotOut.STD_K]
    rec[k, Col.B_STD_HAT] = ro[RobotOut.STD_B]
    rec[k, Col.N_STD_HAT] = ro[RobotOut.STD_N]
    rec[k, Col.M_STD_HAT] = ro[RobotOut.STD_M]
    rec[k, Col.FLEX_FLAGS_HAT] = ro[RobotOut.FLEX_FLAGS]
    rec[k, Col.INERT_FLAGS_HAT] = ro[RobotOut.INERT_FLAGS]


@njit(cache=True)
def robot_step(k: int, arch: int, ast: NDArray[np.float64], held: NDArray[np.float64],
               ap: ArchParams, x: NDArray[np.float64], pp: PlantParams, sensors: Sensors,
               h: float, rcfg: RobotSideConfig, gate: InputGate, filters: Filters,
               est: Estimators, u: NDArray[np.float64], truth: NDArray[np.float64],
               y_meas: NDArray[np.float64], ro: NDArray[np.float64], p_cmd: NDArray[np.float64],
               v_cmd: NDArray[np.float64]) -> float:
    """One tick of the robot side under the command packet ``held``: the plant steps, the
    sensors sample it, the filters and both estimators run. Fills ``u`` (the true signals the
    sensors read; position, velocity and width at the start of the step), ``truth``, ``y_meas``,
    ``ro`` and the command followed (``p_cmd``, ``v_cmd``); returns the width commanded. The
    simulation and the live robot side both call it."""
    u[S_W] = x[X.W]
    for i in range(3):
        u[S_P + i] = x[X.P_EE + i]
        u[S_V + i] = x[X.V_EE + i]
    w_cmd = slave_command(arch, ast, held, ap, h, p_cmd, v_cmd)
    plant_step(x, p_cmd, v_cmd, w_cmd, pp, h, truth)
    u[S_F1] = truth[Truth.F1]
    for i in range(3):
        u[S_F_WRIST + i] = truth[Truth.F_WRIST + i]
    sensor_bank_step(k, u, sensors.hist, sensors.decim, sensors.latency, sensors.sigma,
                     sensors.bias, sensors.resolution, sensors.lo, sensors.hi,
                     sensors.noise[k % sensors.noise.shape[0]], sensors.held, sensors.saturated,
                     y_meas)
    robot_side_tick(k, y_meas, rcfg, gate, filters, est, ro)
    return w_cmd


@njit(cache=True)
def param_packet(ro: NDArray[np.float64], seq: float, t: float,
                 out: NDArray[np.float64]) -> None:
    """The parameter packet ``seq`` stamped ``t`` [s] from the robot side's output ``ro``."""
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


@njit(cache=True)
def _finite(v: float, fallback: float) -> float:
    return v if math.isfinite(v) else fallback


@njit(cache=True)
def force_packet(arch: int, ast: NDArray[np.float64], filters: Filters, ro: NDArray[np.float64],
                 p_cmd: NDArray[np.float64], ap: ArchParams, seq: float, t: float,
                 out: NDArray[np.float64]) -> None:
    """The classic architectures' packet ``seq`` stamped ``t`` [s] from the robot side's gated
    measurements (a sample not yet good reads as zero, or the commanded position)."""
    w = filters.work
    fw = np.empty(3)
    pm = np.empty(3)
    vm = np.empty(3)
    for i in range(3):
        fw[i] = _finite(w[W_CLEAN + S_F_WRIST + i], 0.0)
        pm[i] = _finite(w[W_CLEAN + S_P + i], p_cmd[i])
        vm[i] = _finite(w[W_CLEAN + S_V + i], 0.0)
    out[ForcePacket.SEQ] = seq
    out[ForcePacket.STAMP] = t
    slave_packet(arch, ast, _finite(w[W_CLEAN + S_F1], 0.0), fw, pm, vm,
                 _finite(w[W_CLEAN + S_W], 0.0),
                 _finite(-2.0 * ro[RobotOut.XDOT_PEN], 0.0),  # the width's filtered rate
                 ap, out)


@njit(cache=True)
def operator_step(cfg: Config, dev: NDArray[np.float64], params: NDArray[np.float64],
                  have: bool, age: float, p_i: NDArray[np.float64], v_i: NDArray[np.float64],
                  w_i: float, wdot_i: float, a_i: NDArray[np.float64],
                  g_W: NDArray[np.float64], rp: RenderParams, hp: HandParams, ap: ArchParams,
                  ast: NDArray[np.float64], fade: NDArray[np.float64],
                  po_energy: NDArray[np.float64], h: float, rend: NDArray[np.float64],
                  a_m: NDArray[np.float64]) -> float:
    """One tick of the operator side: render from the newest packet ``params`` (``have``: one
    has arrived; ``age`` [s]: how old it is), fade on link loss, observe both ports' energy and,
    with a hand, move the device. The script's intent is ``p_i``, ``v_i``, ``w_i``, ``wdot_i``,
    ``a_i``. Fills ``rend`` and ``a_m`` (the handle's acceleration); returns the fade gain. The
    simulation and the live operator side both call it."""
    for i in range(3):
        a_m[i] = a_i[i]
    if cfg.arch != ARCH_MMT:
        master_render(cfg.arch, ast, dev, params, have, ap, h, rend)
        clamp_to_device(rp, rend)
    elif cfg.hand_mode:
        render_coupled(dev, params, have, g_W, rp, hp, h, rend)
    else:
        render_step(params, have, w_i, wdot_i, a_m, rp, rend)
    gain = fade_step(fade, age, cfg.link_timeout, cfg.fade_time, h)
    rend[Render.F_FINGER] *= gain
    f3 = np.empty(3)
    v3 = np.empty(3)
    for i in range(3):
        rend[Render.F_HAND + i] *= gain
        f3[i] = rend[Render.F_HAND + i]
        v3[i] = dev[Dev.V + i] if cfg.hand_mode else v_i[i]
    po_step(po_energy, 0, f3, v3, h)  # energy out of the handle
    f1 = np.empty(1)
    v1 = np.empty(1)
    f1[0] = rend[Render.F_FINGER]
    v1[0] = dev[Dev.WDOT] if cfg.hand_mode else wdot_i  # the finger force opens: +w
    po_step(po_energy, 1, f1, v1, h)
    if cfg.arch != ARCH_MMT:
        master_account(ast, dev, f3, rend[Render.F_FINGER], h)
    if cfg.hand_mode:  # the hand feels the forces and moves the device
        v_old = np.empty(3)
        for i in range(3):
            v_old[i] = dev[Dev.V + i]
        hand_device_step(dev, p_i, v_i, w_i, wdot_i, f3, rend[Render.F_FINGER], hp, h)
        for i in range(3):
            a_m[i] = (dev[Dev.V + i] - v_old[i]) / h
    return gain


@njit(cache=True)
def command_packet(cfg: Config, dev: NDArray[np.float64], p_i: NDArray[np.float64],
                   v_i: NDArray[np.float64], w_i: float, wdot_i: float,
                   ast: NDArray[np.float64], ap: ArchParams, seq: float, t: float,
                   out: NDArray[np.float64]) -> None:
    """The operator side's command ``seq`` stamped ``t`` [s]: the device's pose and grip (with
    a hand) or the script's, and what the architecture adds."""
    out[CommandPacket.SEQ] = seq
    out[CommandPacket.STAMP] = t
    for i in range(3):
        out[CommandPacket.P + i] = dev[Dev.P + i] if cfg.hand_mode else p_i[i]
        out[CommandPacket.V + i] = dev[Dev.V + i] if cfg.hand_mode else v_i[i]
    out[CommandPacket.W] = dev[Dev.W] if cfg.hand_mode else w_i
    out[CommandPacket.WDOT] = dev[Dev.WDOT] if cfg.hand_mode else wdot_i
    if cfg.arch != ARCH_MMT:
        master_command(cfg.arch, ast, dev, ap, out)


@njit(cache=True)
def record_robot_truth(rec: NDArray[np.float64], k: int, u: NDArray[np.float64],
                       truth: NDArray[np.float64], pp: PlantParams, p_cmd: NDArray[np.float64],
                       w_cmd: float) -> None:
    """Row ``k``'s simulator truth and the command the robot followed."""
    rec[k, Col.W_TRUE] = u[S_W]
    for i in range(3):
        rec[k, Col.P_EE_X_TRUE + i] = u[S_P + i]
        rec[k, Col.V_EE_X_TRUE + i] = u[S_V + i]
        rec[k, Col.P_CMD_X_RX + i] = p_cmd[i]
        rec[k, Col.A_EE_X_TRUE + i] = truth[Truth.A_EE + i]
        rec[k, Col.A_OBJ_X_TRUE + i] = truth[Truth.A_O + i]
        rec[k, Col.F_WRIST_X_TRUE + i] = truth[Truth.F_WRIST + i]
    rec[k, Col.W_CMD_RX] = w_cmd
    rec[k, Col.S_TRUE] = truth[Truth.S]
    rec[k, Col.X1_TRUE] = truth[Truth.X1]
    rec[k, Col.X2_TRUE] = truth[Truth.X2]
    rec[k, Col.X1DOT_TRUE] = truth[Truth.X1DOT]
    rec[k, Col.F1_TRUE] = truth[Truth.F1]
    rec[k, Col.F2_TRUE] = truth[Truth.F2]
    rec[k, Col.SLIP_TRUE] = truth[Truth.SLIP]
    rec[k, Col.K_TRUE] = pp.K
    rec[k, Col.B_TRUE] = pp.B
    rec[k, Col.N_TRUE] = pp.n


@njit(cache=True)
def record_sequences(rec: NDArray[np.float64], k: int, cmd_tx: float, cmd_rx: float,
                     param_tx: float, param_rx: float) -> None:
    """Row ``k``'s link sequence numbers (NaN: none): the command sent and the one followed, the
    parameter packet sent and the one rendered from. A live side writes its own two (NaN skips
    a column)."""
    if not math.isnan(cmd_tx):
        rec[k, Col.SEQ_CMD_TX] = cmd_tx
    if not math.isnan(cmd_rx):
        rec[k, Col.SEQ_CMD_RX] = cmd_rx
    if not math.isnan(param_tx):
        rec[k, Col.SEQ_PARAM_TX] = param_tx
    if not math.isnan(param_rx):
        rec[k, Col.SEQ_PARAM_RX] = param_rx


@njit(cache=True)
def record_operator_side(rec: NDArray[np.float64], k: int, hand_mode: int,
                         dev: NDArray[np.float64], p_i: NDArray[np.float64],
                         v_i: NDArray[np.float64], w_i: float, wdot_i: float,
                         params: NDArray[np.float64], have: bool, age: float,
                         rend: NDArray[np.float64], gain: float, po_energy: NDArray[np.float64],
                         a_m: NDArray[np.float64], ast: NDArray[np.float64]) -> None:
    """Row ``k``'s operator-side columns: the intent, the device, what arrived, what it
    rendered."""
    for i in range(3):
        rec[k, Col.P_CMD_X_TX + i] = p_i[i]
        rec[k, Col.M_X_RX + i] = params[ParamPacket.M + i] if have else np.nan
        rec[k, Col.F_HAND_X_RENDER + i] = rend[Render.F_HAND + i]
        rec[k, Col.F_HAND_X_RAW + i] = rend[Render.F_HAND_RAW + i]
        rec[k, Col.A_HAND_X_MASTER + i] = a_m[i]
        rec[k, Col.P_HAND_X_MASTER + i] = dev[Dev.P + i] if hand_mode else p_i[i]
        rec[k, Col.V_HAND_X_MASTER + i] = dev[Dev.V + i] if hand_mode else v_i[i]
    rec[k, Col.W_CMD_TX] = w_i
    nan = np.nan
    rec[k, Col.K_RX] = params[ParamPacket.K] if have else nan
    rec[k, Col.B_RX] = params[ParamPacket.B] if have else nan
    rec[k, Col.N_RX] = params[ParamPacket.N_EXP] if have else nan
    rec[k, Col.PARAM_AGE_RX] = age if have else nan
    rec[k, Col.FLEX_FLAGS_RX] = params[ParamPacket.FLAGS_FLEX] if have else nan
    rec[k, Col.INERT_FLAGS_RX] = params[ParamPacket.FLAGS_INERT] if have else nan
    rec[k, Col.F_FINGER_RENDER] = rend[Render.F_FINGER]
    rec[k, Col.FADE_GAIN_RENDER] = gain
    rec[k, Col.E_HAND_PO] = po_energy[0]
    rec[k, Col.E_FINGER_PO] = po_energy[1]
    rec[k, Col.F_FINGER_RAW] = rend[Render.F_FINGER_RAW]
    rec[k, Col.W_GRIP_MASTER] = dev[Dev.W] if hand_mode else w_i
    rec[k, Col.WDOT_GRIP_MASTER] = dev[Dev.WDOT] if hand_mode else wdot_i
    rec[k, Col.E_PC_MASTER] = ast[Arch.E_PC_M] + ast[Arch.E_PC_M + 1]


@njit(cache=True)
def run_ticks(
    k0: int,
    k1: int,
    cfg: Config,
    script: Script,
    link: Link,
    x: NDArray[np.float64],
    pp: PlantParams,
    sensors: Sensors,
    rcfg: RobotSideConfig,
    gate: InputGate,
    filters: Filters,
    est: Estimators,
    rp: RenderParams,
    dev: NDArray[np.float64],
    hp: HandParams,
    ap: ArchParams,
    ast: NDArray[np.float64],
    rec: NDArray[np.float64],
) -> None:
    """Run ticks ``k0`` to ``k1 - 1``, writing record rows ``k0`` to ``k1 - 1``."""
    h = cfg.h
    truth = np.zeros(N_TRUTH)
    u = np.zeros(N_SENSOR)
    y_meas = np.zeros(N_SENSOR)
    ro = np.zeros(N_OUT)
    cmd_tx = np.zeros(N_CMD)
    cmd_rx = np.zeros(N_CMD)
    par_tx = np.zeros(N_PARAM)
    par_rx = np.zeros(N_PARAM)
    rend = np.zeros(N_RENDER)
    a_m = np.zeros(3)
    db_now = np.zeros(5)
    p_cmd = np.zeros(3)
    v_cmd = np.zeros(3)
    mmt = cfg.arch == ARCH_MMT
    c = link.counters
    held = link.cmd_held
    for k in range(k0, k1):
        t = k * h
        # 1. operator side sends its command: the script, or the device the hand moves
        command_packet(cfg, dev, script.p[k], script.v[k], script.w[k], script.wdot[k], ast, ap,
                       k, t, cmd_tx)
        link_send(k, cmd_tx, link.fwd_p, link.fwd)

        # 2. robot side takes the newest command that has arrived and is neither stale nor old
        while link_pop(k, link.fwd, cmd_rx):
            if rx_accept(cmd_rx[CommandPacket.SEQ], cmd_rx[CommandPacket.STAMP] / h, k,
                         link.rx_cmd_last, link.rx_cmd_counts, cfg.max_age) == RX_ACCEPTED:
                held[:] = cmd_rx
                c[L_LAST_CMD_SEQ] = int(cmd_rx[CommandPacket.SEQ])
                c[L_HAVE_CMD] = 1
            else:
                c[L_DROPPED_CMD] += 1

        # 3-4. the robot side: plant, sensors, filters and both estimators
        w_cmd = robot_step(k, cfg.arch, ast, held, ap, x, pp, sensors, h, rcfg, gate, filters,
                           est, u, truth, y_meas, ro, p_cmd, v_cmd)

        # 5. parameter packets to the operator side (the classic architectures: force packets,
        # every tick), and what arrives there
        send = mmt and k % cfg.packet_period == 0
        if send and cfg.deadband > 0.0:
            db_now[0] = ro[RobotOut.K]
            db_now[1] = ro[RobotOut.B]
            db_now[2] = ro[RobotOut.N_EXP]
            db_now[3] = ro[RobotOut.M]
            db_now[4] = ro[RobotOut.W0]
            send = deadband_should_send(db_now, link.db_last, k, link.db_tick[0], cfg.deadband,
                                        cfg.keepalive)
            if send:
                link.db_last[:] = db_now
                link.db_tick[0] = k
        if send:
            c[L_PARAM_SEQ_TX] += 1
            param_packet(ro, c[L_PARAM_SEQ_TX], t, par_tx)
            link_send(k, par_tx, link.bwd_p, link.bwd)
        if not mmt:
            c[L_PARAM_SEQ_TX] += 1
            force_packet(cfg.arch, ast, filters, ro, p_cmd, ap, c[L_PARAM_SEQ_TX], t, par_tx)
            link_send(k, par_tx, link.bwd_p, link.bwd)
        while link_pop(k, link.bwd, par_rx):
            if rx_accept(par_rx[ParamPacket.SEQ], par_rx[ParamPacket.STAMP] / h, k,
                         link.rx_par_last, link.rx_par_counts, cfg.max_age) == RX_ACCEPTED:
                link.param_rx[:] = par_rx
                c[L_LAST_PARAM_SEQ] = int(par_rx[ParamPacket.SEQ])
                c[L_HAVE_PARAM] = 1
            else:
                c[L_DROPPED_PARAM] += 1

        # 6. operator side renders from its local models; the hand moves the device
        have = c[L_HAVE_PARAM] == 1
        age = t - link.param_rx[ParamPacket.STAMP] if have else np.inf
        gain = operator_step(cfg, dev, link.param_rx, have, age, script.p[k], script.v[k],
                             script.w[k], script.wdot[k], script.a[k], est.g_W, rp, hp, ap, ast,
                             link.fade, link.po_energy, h, rend, a_m)

        # 7. record
        rec[k, Col.T] = t
        record_robot_side(rec, k, y_meas, ro)
        record_robot_truth(rec, k, u, truth, pp, p_cmd, w_cmd)
        record_operator_side(rec, k, cfg.hand_mode, dev, script.p[k], script.v[k], script.w[k],
                             script.wdot[k], link.param_rx, c[L_HAVE_PARAM] == 1, age, rend,
                             gain, link.po_energy, a_m, ast)
        record_sequences(rec, k, cmd_tx[CommandPacket.SEQ],
                         held[CommandPacket.SEQ] if c[L_HAVE_CMD] == 1 else np.nan,
                         par_tx[ParamPacket.SEQ] if send or not mmt else np.nan,
                         link.param_rx[ParamPacket.SEQ] if c[L_HAVE_PARAM] == 1 else np.nan)
