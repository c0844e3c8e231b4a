"""The builder: one scenario in, every block's bundle out, and the run that steps them.

This is the only place that reads a :class:`~mmtele.scenario.Scenario` and turns it into the
blocks' parameters and state, one function per block: :func:`build_robot_side`,
:func:`build_operator_side`, :func:`build_sim_robot`, :func:`build_sim_device` and
:func:`build_channel`. A live side builds only its own side and its backend; a simulation builds
all five (:class:`Simulation`). Experiments call :func:`build` and :meth:`Simulation.run`; they
never reach into a block.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy import signal

from mmtele.backends.sim_device import (
    Hand,
    HandParams,
    Script,
    SimDevice,
    device_state_init,
)
from mmtele.backends.sim_robot import SimRobot
from mmtele.baselines.architectures import (
    ARCH_MMT,
    ARCHITECTURES,
    ArchParams,
    operator_end_init,
    robot_end_init,
)
from mmtele.channel.checks import box_for, open_box
from mmtele.channel.network import N_DRAW, LinkParams, LinkStat, link_state
from mmtele.channel.packets import (
    KIND_COMMAND,
    KIND_FORCES,
    KIND_PARAMS,
    CommandPacket,
    ParamPacket,
)
from mmtele.channel.policy import N_WATCHED, SendPolicy, send_state
from mmtele.channel.receiver import RxState, rx_counts, rx_state
from mmtele.estimation.flexible import thesis_flexible_theta0
from mmtele.estimation.flexible_robust import (
    FLEX_DOUBLE_STAGE,
    FLEX_GAUSS_NEWTON,
    FLEX_KELVIN_VOIGT,
    FLEX_METHODS,
    FLEX_RELAXING,
    FLEX_SELECT,
    FLEX_THESIS,
    WW_SIZE,
    flexible_contact_model,
    flexible_states,
)
from mmtele.estimation.inertial import INERT_METHODS, MW_SIZE, mass_bias_state
from mmtele.estimation.info_rls import (
    ALARM_STORMS,
    HOLD_DATA,
    HOLD_DATA_ARMED,
    HOLD_DECLARED,
    IRConfig,
    ir_sigma2,
)
from mmtele.estimation.relaxing import BANK_EVERY, TAU_BANK, member, relax_bank, relax_memory
from mmtele.estimation.relaxing import M_BEST as RELAX_BEST
from mmtele.estimation.selection import SEL_CHOSEN, select_state
from mmtele.models.contact import (
    CONTACT_HUNT_CROSSLEY,
    CONTACT_KELVIN_VOIGT,
    CONTACT_MODELS,
    CONTACT_RELAXING,
)
from mmtele.models.inertial import GRAVITY_W
from mmtele.operator.coupling import CouplingParams, Rendered, rendered_init
from mmtele.operator.render import Render, RenderParams
from mmtele.operator.side import OperatorSide, OperatorTickConfig
from mmtele.physics.plant import N_TRUTH, PlantParams, plant_init
from mmtele.physics.sensors import Sensors
from mmtele.record import COLUMNS, N_COLUMNS
from mmtele.robot.controller import ControllerParams
from mmtele.robot.gate import input_gate
from mmtele.robot.limiter import REF_N, REF_P, LimiterParams
from mmtele.robot.processing import (
    N_OUT,
    N_ROW,
    N_WORK,
    SHIFT_METHODS,
    Estimators,
    Filters,
    RobotTickConfig,
)
from mmtele.robot.safety import ReflexParams, safety_state, safety_summary
from mmtele.robot.side import RobotControl, RobotSend, RobotSide
from mmtele.scenario import (
    ContactConfig,
    LinkConfig,
    ScalarSensorConfig,
    Scenario,
    VectorSensorConfig,
)
from mmtele.seam import (
    N_DCMD,
    N_DSTATE,
    N_RCMD,
    N_RMEAS,
    N_SENSOR,
    SENSOR_NAMES,
)
from mmtele.signals.filters import design_lowpass
from mmtele.simulation.loop import SimChannel, run_ticks
from mmtele.simulation.tapes import PIECE, Tapes, ring_rows

__all__ = ["SENSOR_NAMES", "RunResult", "Simulation", "build", "build_channel",
           "build_operator_side", "build_robot_side", "build_sim_device", "build_sim_robot",
           "plant_params"]
def _link_params(sc: Scenario, lc: LinkConfig) -> LinkParams:
    """A link direction's parameters in ticks."""
    h = sc.dt
    b = lc.burst
    return LinkParams(
        delay=lc.delay / h, vary=lc.vary / h, vary_period=lc.vary_period / h,
        jitter=lc.jitter / h, loss=lc.loss, burst_p_gb=b.p_gb if b else 0.0,
        burst_p_bg=b.p_bg if b else 0.0, burst_loss=b.loss if b else 0.0,
        duplicate=lc.duplicate, rate=(lc.rate * h) if lc.rate else np.inf,
        queue_ticks=lc.queue / h,
        outage_start=lc.outage.start / h if lc.outage else -1.0,
        outage_end=(lc.outage.start + lc.outage.duration) / h if lc.outage else -1.0)


def _first_order_alpha(cutoff: float, h: float) -> float:
    """Smoothing factor of a first-order low-pass at ``cutoff`` [Hz] stepped every ``h`` [s]:
    ``y += alpha (x - y)`` with ``alpha = 1 - exp(-2 pi f h)``."""
    return 1.0 - float(np.exp(-2.0 * np.pi * cutoff * h))


def _capacity(sc: Scenario, lc: LinkConfig, period: int) -> int:
    """Slots for the packets a direction can have in flight (sent every ``period`` ticks)."""
    longest = lc.delay + lc.vary + 6.0 * lc.jitter + lc.queue
    return int(2 * (sc.ticks(longest) // period + 2) + 8)


def plant_params(sc: Scenario) -> PlantParams:
    """The plant's parameters from a scenario."""
    obj = sc.object
    c = obj.contact
    g = GRAVITY_W
    return PlantParams(
        ee_mass=sc.robot.ee_mass, obj_mass=obj.mass, w0=obj.width,
        contact=CONTACT_MODELS[c.model], K=c.K, B=c.B, n=c.n,
        shift_free=1.0 if obj.shift else 0.0,
        mu=obj.friction.mu, k_t=obj.friction.stiffness, c_t=obj.friction.damping,
        g_x=float(g[0]), g_y=float(g[1]), g_z=float(g[2]),
        **_relax_params(c),
    )


def _relax_params(c: ContactConfig) -> dict[str, float]:
    """The plant's relaxing-branch parameters: each branch's stiffness [N/m] and time
    constant [s]; an absent branch has ``k = 0``."""
    out = {}
    for i in range(2):
        b = c.relax[i] if i < len(c.relax) else None
        out[f"k_r{i + 1}"] = b.k if b else 0.0
        out[f"tau_r{i + 1}"] = b.tau if b else 1.0
    return out


def controller_params(sc: Scenario) -> ControllerParams:
    """The robot side's controller gains and limits from a scenario."""
    r = sc.robot
    return ControllerParams(kp=r.kp, kd=r.kd_value, grip_gain=r.gripper.gain,
                            grip_speed_max=r.gripper.speed_max,
                            grip_force_max=r.gripper.force_max)


def _sensor_rows(sc: Scenario) -> list[tuple[float, float, float, float, float, float, float]]:
    """(rate, latency, sigma, bias, resolution, lo, hi) per channel, in bank order."""
    s = sc.sensors
    rows = []

    def scalar(cfg: ScalarSensorConfig) -> None:
        rows.append((cfg.rate, cfg.latency, cfg.noise, cfg.bias, cfg.resolution, *cfg.range))

    def vector(cfg: VectorSensorConfig) -> None:
        for i in range(3):
            rows.append((cfg.rate, cfg.latency, cfg.noise[i], cfg.bias[i], cfg.resolution,
                         *cfg.range))

    scalar(s.finger_force)
    scalar(s.grip_width)
    vector(s.ee_pose)
    vector(s.ee_twist)
    vector(s.wrist_wrench)
    return rows


def script_of(sc: Scenario) -> Script:
    """The operator's intent, sampled at the scenario's rate: an empty tape that
    :class:`~mmtele.simulation.tapes.Tapes` fills ahead of the ticks."""
    rows = ring_rows(sc.n_ticks)
    return Script(np.zeros((rows, 3)), np.zeros((rows, 3)), np.zeros((rows, 3)),
                  np.zeros(rows), np.zeros(rows), max(sc.n_ticks, 1))


def arch_params(sc: Scenario) -> ArchParams:
    """The classic architectures' design constants (both ends use them)."""
    m, h = sc.operator_side, sc.dt
    return ArchParams(dfr_damping_hand=m.dfr.damping_hand, dfr_damping_grip=m.dfr.damping_grip,
                      wave_b_hand=m.wave.hand_impedance, wave_b_grip=m.wave.grip_impedance,
                      reflect_alpha=_first_order_alpha(m.dfr.force_cutoff, h),
                      grip_gain=sc.robot.gripper.gain,
                      wave_alpha=_first_order_alpha(m.wave.filter, h),
                      kp=sc.robot.kp, kd=sc.robot.kd_value, wave_d_grip=m.wave.grip_damping,
                      grip_force_scale=m.grip_force_scale, hand_force_scale=m.hand_force_scale)


def _packet_period(sc: Scenario) -> int:
    return sc.ticks(1.0 / sc.estimation.packet_rate)


def build_sim_robot(sc: Scenario) -> SimRobot:
    """The simulated robot backend: the plant at rest holding the object, and its sensors."""
    n, h = sc.n_ticks, sc.dt
    pp = plant_params(sc)
    x = plant_init(pp, np.array(sc.robot.start_position), sc.operator.hold_width, sc.robot.kp)
    rows = np.array(_sensor_rows(sc))
    decim = np.rint((1.0 / h) / rows[:, 0]).astype(np.int64)
    latency = np.rint(rows[:, 1] / h).astype(np.int64)
    sensors = Sensors(
        hist=np.zeros((int(latency.max()) + 1, N_SENSOR)), decim=decim, latency=latency,
        sigma=rows[:, 2].copy(), bias=rows[:, 3].copy(), resolution=rows[:, 4].copy(),
        lo=rows[:, 5].copy(), hi=rows[:, 6].copy(),
        noise=np.zeros((ring_rows(n), N_SENSOR)),  # a tape: Tapes fills it
        held=np.zeros(N_SENSOR), saturated=np.zeros(N_SENSOR, dtype=np.int64),
    )
    return SimRobot(x=x, pp=pp, sensors=sensors, h=h, truth=np.zeros(N_TRUTH),
                    u=np.zeros(N_SENSOR))


def estimator_counters(rs: RobotSide) -> dict[str, Any]:
    """How many samples each estimator used and skipped, how often each reset on a detected
    change and how often its detector disarmed in a storm of resets, and the residual's standard
    deviation each estimated from the data at the end (:func:`mmtele.estimation.info_rls.ir_sigma2`;
    [N]), beside the noise it declared."""
    est, cfg = rs.est, rs.cfg
    # the relaxing bank's counters are its best member's, the one whose predictions it uses;
    # select's, the chosen class's
    chosen = (int(est.select[SEL_CHOSEN]) if cfg.flex_method == FLEX_SELECT
              else CONTACT_RELAXING if cfg.flex_method == FLEX_RELAXING else -1)
    flex = (member(est.flex_bank, int(est.relax_br[RELAX_BEST])) if chosen == CONTACT_RELAXING
            else est.flex_kv if chosen == CONTACT_KELVIN_VOIGT else est.flex_st1)
    out = {
        "flexible_resets": int(flex.counts[3]),
        "inertial_resets": int(est.inert_st.counts[3]),
        "flexible_reset_storms": int(flex.alarm[ALARM_STORMS]),
        "inertial_reset_storms": int(est.inert_st.alarm[ALARM_STORMS]),
        "flexible_noise_estimated_N": math.sqrt(ir_sigma2(flex, cfg.flex_cfg1)),
        "flexible_noise_declared_N": math.sqrt(cfg.flex_cfg1.sigma2),
        "inertial_noise_estimated_N": math.sqrt(ir_sigma2(est.inert_st, cfg.inert_cfg)),
        "inertial_noise_declared_N": math.sqrt(cfg.inert_cfg.sigma2),
        "flexible_used": int(est.flex_counts[0]),
        "flexible_skipped": int(est.flex_counts[1]),
        "inertial_used": [int(v) for v in est.inert_counts[:, 0]],
        "inertial_skipped": [int(v) for v in est.inert_counts[:, 1]],
    }
    if cfg.flex_method in (FLEX_RELAXING, FLEX_SELECT):
        out["relaxing_resets_per_member"] = [int(v) for v in est.flex_bank.counts[:, 3]]
    return out


def _robot_control(sc: Scenario) -> RobotControl:
    """The robot side's control: its controller, the architecture's robot end, the held
    command, the reference limiter and the reflexes."""
    h = sc.dt
    held = np.zeros(CommandPacket.N_FIELDS)
    held[CommandPacket.SEQ] = -1
    held[CommandPacket.P:CommandPacket.P + 3] = sc.robot.start_position
    held[CommandPacket.W] = sc.operator.hold_width
    p0 = np.array(sc.robot.start_position)
    arch = ARCHITECTURES[sc.operator_side.architecture]
    sf = sc.safety
    ref = np.zeros(REF_N)
    ref[REF_P:REF_P + 3] = p0
    return RobotControl(ctrl=controller_params(sc), arch=arch, ap=arch_params(sc),
                           end=robot_end_init(p0, sc.operator.hold_width), h=h, held=held,
                           target=np.zeros(6), cmd=np.zeros(N_RCMD),
                           lim=LimiterParams(v_max=sf.speed_max, a_max=sf.acceleration_max,
                                             a_stop=sf.stop_deceleration,
                                             omega=2.0 * math.pi * sf.limiter_bandwidth),
                           ref=ref,
                           rp=ReflexParams(finger_max=sf.finger_force_max,
                                           wrist_max=sf.wrist_force_max,
                                           width_max=sf.width_max, timeout=sc.link_timeout,
                                           grip_margin=sf.grip_margin,
                                           grip_rule=1 if sf.grip_on_fade == "hold" else 0),
                           safe=safety_state())


def _estimators(sc: Scenario, flex_method: int, sigma_f: float, sigma_i: float,
                w0: float) -> Estimators:
    """Fresh states of every estimator the robot side holds, at the scenario's initial guesses,
    for finger-force noise ``sigma_f`` and wrist-force noise ``sigma_i`` [N] and the object
    width ``w0`` [m] the flexible estimator assumes."""
    fe = sc.estimation.flexible
    ie = sc.estimation.inertial
    n0 = min(max(fe.n0, fe.n_range[0]), fe.n_range[1])
    st1, st2 = flexible_states(
        flex_method if flex_method != FLEX_THESIS else FLEX_METHODS["gauss_newton"],
        fe.K0, fe.B0, n0, sigma_f, fe.P0, fe.n_range, w0 if fe.refine_width else None)
    return Estimators(
        flex_theta=thesis_flexible_theta0(fe.K0, fe.B0, fe.n0),
        flex_P=fe.P0 * np.eye(3), flex_phi=np.zeros(3),
        flex_counts=np.zeros(2, dtype=np.int64),
        inert_m=np.full(3, ie.m0), inert_P=np.full(3, ie.P0),
        inert_counts=np.zeros((3, 2), dtype=np.int64), g_W=GRAVITY_W.copy(),
        flex_st1=st1, flex_st2=st2,
        inert_st=mass_bias_state(ie.m0, sigma_i, ie.P0, ie.bias, ie.m_max),
        width_watch=np.zeros(WW_SIZE + 6),
        flex_bank=relax_bank(fe.K0, fe.B0, n0, sigma_f, fe.P0, fe.n_range),
        relax_br=relax_memory(fe.K0, fe.B0, n0), relax_taus=TAU_BANK.copy(),
        flex_kv=flexible_states(FLEX_KELVIN_VOIGT, fe.K0, fe.B0, n0, sigma_f, fe.P0)[0],
        kv_watch=np.zeros(WW_SIZE + 6), mass_watch=np.zeros(MW_SIZE),
        select=select_state(3, CONTACT_HUNT_CROSSLEY), select_rows=np.zeros((3, N_ROW)),
        select_frozen=np.full((3, 5), np.nan), select_fhat=np.zeros(3),
        select_counts=np.zeros(2, dtype=np.int64),
    )


def build_robot_side(sc: Scenario) -> RobotSide:
    """The robot side: its controller, input gate, filters, estimators and send policy."""
    h = sc.dt
    rows = np.array(_sensor_rows(sc))
    sos = design_lowpass(sc.signals.cutoff, 1.0 / h, sc.signals.order)
    n_sec = sos.shape[0]
    filters = Filters(
        sos=sos, zi=np.ascontiguousarray(signal.sosfilt_zi(sos)),
        z_meas=np.zeros((N_SENSOR, n_sec, 2)), z_rate=np.zeros((4, n_sec, 2)),
        z_force=np.zeros((5, n_sec, 2)), d_prev=np.zeros(4), work=np.zeros(N_WORK),
        span=np.array([1.0, 1.0, 0.0, np.nan]), z_span=np.zeros((1, n_sec, 2)),
    )
    fe = sc.estimation.flexible
    ie = sc.estimation.inertial
    w0 = fe.width if fe.width is not None else sc.object.width
    flex_method = FLEX_METHODS[fe.method]
    sigma_f = fe.noise if fe.noise is not None else max(sc.sensors.finger_force.noise, 1e-6)
    sigma_i = ie.noise if ie.noise is not None else max(max(sc.sensors.wrist_wrench.noise),
                                                        1e-6)
    est = _estimators(sc, flex_method, sigma_f, sigma_i, w0)

    def core(c: Any, lam: float, sigma: float, step_max: float, detect: bool = True,
             hold: int = HOLD_DECLARED) -> IRConfig:
        return IRConfig(lam=lam, sigma2=sigma * sigma, tol=c.tol, dead_zone=c.dead_zone,
                        step_max=step_max, tol_step=c.tol_step,
                        reset_threshold=c.reset_threshold if detect else np.inf, hold=hold)
    # Gauss-Newton holds its directions at the data's noise once it has fitted, at the declared
    # before (info_rls.HOLD_DATA_ARMED): at the declared, a MuJoCo block's unmodelled force
    # under a held grip slid K and n along their ridge to n's bound. With the width estimated
    # it holds at the declared: a wrong width's misfit, read as noise, held the width (from
    # 52 mm, 3 mm off after 25 s of squeezing on the native plant, against 0.1 mm). The double
    # stage holds at the data's: its stages' information is large from the first samples, and
    # at the declared noise its second stage slid along the ridge (K +127 % on a MuJoCo
    # block). The inertial estimator and Kelvin-Voigt hold as they did: at the data's,
    # mass_bias's bias prior of 0.1 N weakened and the mass left its 1 % band by 6 % in a
    # MuJoCo carry.
    flex_hold = {FLEX_DOUBLE_STAGE: HOLD_DATA, FLEX_RELAXING: HOLD_DATA_ARMED,
                 FLEX_SELECT: HOLD_DATA_ARMED,
                 FLEX_GAUSS_NEWTON: HOLD_DECLARED if fe.refine_width else HOLD_DATA_ARMED}.get(
        flex_method, HOLD_DECLARED)
    cfg = RobotTickConfig(
        h=h, flex_lam=fe.forgetting, flex_w0=w0, inert_lam=ie.forgetting,
        force_stages=sc.signals.force_stages, flex_method=flex_method,
        inert_method=INERT_METHODS[ie.method],
        flex_cfg1=core(fe, fe.forgetting, sigma_f, fe.step_max, hold=flex_hold),
        # stage 2 of double_stage regresses ln F, whose residual mixes noise and the model's
        # curvature: stage 1, on F itself, does the change detection for both. Its declared
        # noise, the relative force noise at 10 N, is a prior only: held at it, on a MuJoCo
        # block, stage 2 slid along ln K + n ln x and ended K +127 % off
        flex_cfg2=core(fe, fe.forgetting, sigma_f / 10.0, fe.step_max, detect=False,
                       hold=flex_hold),
        inert_cfg=core(ie, ie.forgetting, sigma_i, np.inf),
        accel_gate=ie.accel_gate, shift_compensation=SHIFT_METHODS[fe.shift_compensation_used],
        relax_cfg=core(fe, fe.forgetting ** BANK_EVERY, sigma_f, fe.step_max, hold=flex_hold),
    )
    ch = sc.channel
    control = _robot_control(sc)
    send = RobotSend(pol=SendPolicy(period=_packet_period(sc), deadband=ch.deadband or 0.0,
                                    keepalive=max(1, sc.ticks(ch.keepalive))),
                     tx=send_state(), watched=np.zeros(N_WATCHED),
                     contact=flexible_contact_model(flex_method))
    return RobotSide(control=control, cfg=cfg, gate=input_gate(rows[:, 5], rows[:, 6]),
                     filters=filters, est=est, ro=np.zeros(N_OUT), send=send)


def build_operator_side(sc: Scenario) -> OperatorSide:
    """The operator side: rendering, the device's limits, the fade and the energy observers."""
    m, h = sc.operator_side, sc.dt
    hc = m.hand
    g = GRAVITY_W
    return OperatorSide(
        cfg=OperatorTickConfig(h=h, link_timeout=sc.link_timeout, fade_time=m.fade_time,
                           coupled=1 if m.operator == "hand" else 0,
                           arch=ARCHITECTURES[m.architecture]),
        rp=RenderParams(grip_force_scale=m.grip_force_scale,
                        hand_force_scale=m.hand_force_scale,
                        grip_force_limit=m.grip_force_limit,
                        hand_force_limit=m.hand_force_limit,
                        g_x=float(g[0]), g_y=float(g[1]), g_z=float(g[2]),
                        shift=1.0 if m.render_shift else 0.0,
                        grip_slew=m.grip_force_rate_max * h, hand_slew=m.hand_force_rate_max * h,
                        h=h),
        cp=CouplingParams(k_c=hc.coupling_stiffness, b_c=hc.coupling_damping,
                          rate=hc.update_rate, unsure=hc.unsure_rate),
        ap=arch_params(sc), end=operator_end_init(),
        rendered=rendered_init(np.array(sc.robot.start_position)),
        fade=np.zeros(1), po_energy=np.zeros(2), params=np.zeros(ParamPacket.N_FIELDS),
        have=np.zeros(1, np.int64), ds=np.zeros(N_DSTATE), rend=np.zeros(int(Render.N_OUT)),
        force=np.zeros(N_DCMD), slewed=np.zeros(2))


def build_sim_device(sc: Scenario) -> SimDevice:
    """The simulated device backend: the scripted operator, as a position source or a hand."""
    hc = sc.operator_side.hand
    return SimDevice(
        state=device_state_init(np.array(sc.robot.start_position), sc.operator.hold_width),
        hand=np.zeros(int(Hand.N)),
        hp=HandParams(handle_mass=hc.handle_mass, K_h=hc.stiffness, B_h=hc.damping,
                      grip_mass=hc.grip_mass, K_g=hc.grip_stiffness, B_g=hc.grip_damping,
                      I_h=hc.correction, I_g=hc.grip_correction),
        script=script_of(sc), hand_mode=1 if sc.operator_side.operator == "hand" else 0, h=sc.dt)


def build_channel(sc: Scenario) -> SimChannel:
    """The simulated channel, both directions, with their receivers."""
    n = sc.n_ticks
    arch = ARCHITECTURES[sc.operator_side.architecture]
    period = _packet_period(sc)
    period_back = period if arch == ARCH_MMT else 1  # the baselines send forces every tick
    ch = sc.channel
    fwd = link_state(_capacity(sc, ch.forward, 1), int(CommandPacket.N_FIELDS),
                     np.zeros((ring_rows(n), N_DRAW)))  # tapes: Tapes fills them
    bwd = link_state(_capacity(sc, ch.backward, period_back), int(ParamPacket.N_FIELDS),
                     np.zeros((ring_rows(n), N_DRAW)))
    back = KIND_PARAMS if arch == ARCH_MMT else KIND_FORCES
    return SimChannel(
        fwd=fwd, bwd=bwd, fwd_p=_link_params(sc, ch.forward), bwd_p=_link_params(sc, ch.backward),
        # the classic baselines (simulation only) take any finite command: a box would change
        # the loop they close through the operator
        rx_cmd=rx_state(KIND_COMMAND, ch.max_age,
                        box_for(KIND_COMMAND, sc.safety) if arch == ARCH_MMT else open_box(),
                        sc.safety.clock_tolerance),
        rx_par=rx_state(back, ch.max_age, box_for(back, sc.safety), sc.safety.clock_tolerance),
        kind_back=back,
        cmd_tx=np.zeros(CommandPacket.N_FIELDS), cmd_rx=np.zeros(CommandPacket.N_FIELDS),
        par_tx=np.zeros(ParamPacket.N_FIELDS), par_rx=np.zeros(ParamPacket.N_FIELDS))


@dataclass
class RunResult:
    """A finished run: the record (N, N_COLUMNS), its column names, and the run's counters."""

    scenario: Scenario
    record: NDArray[np.float64]
    columns: tuple[str, ...] = tuple(COLUMNS)
    counters: dict[str, Any] = field(default_factory=dict)
    wall_s: float = 0.0

    def col(self, name: str) -> NDArray[np.float64]:
        """One column by name."""
        return self.record[:, self.columns.index(name)]


class Simulation:
    """A built run: the five blocks' bundles, their tapes, and the compiled loop that steps
    them.

    With ``keep`` (the default) the record of every tick stays in memory (``self.record``,
    ``(n_ticks, N_COLUMNS)``), as a study or a test wants it. Without, ``self.record`` is a
    buffer of one piece and :meth:`run` hands each piece's rows to its ``sink`` as they are
    made: memory then holds a piece whatever the run's length (:mod:`mmtele.runs` streams them
    to disk)."""

    def __init__(self, sc: Scenario, keep: bool = True) -> None:
        self.scenario = sc
        self.robot_side = build_robot_side(sc)
        self.robot = build_sim_robot(sc)
        self.operator_side = build_operator_side(sc)
        self.device = build_sim_device(sc)
        self.channel = build_channel(sc)
        self.tapes = Tapes(sc, self.robot, self.device, (self.channel.fwd, self.channel.bwd))
        self.meas = np.zeros(N_RMEAS)
        self.keep = keep
        self.record = np.full((sc.n_ticks if keep else min(sc.n_ticks, PIECE), N_COLUMNS),
                              np.nan)
        self.row0 = 0  # the tick of the buffer's first row (0 when the record is kept whole)
        self.k = 0
        self.changes = sorted((sc.ticks(ch.at), ch) for ch in sc.object.changes)

    @property
    def n_ticks(self) -> int:
        return self.scenario.n_ticks

    def advance(self, n_ticks: int) -> int:
        """Run up to ``n_ticks`` more ticks (at most one piece's worth without ``keep``);
        returns how many ran. A step change of the object (``object.changes``) takes effect at
        the start of its tick."""
        k_end = min(self.k + n_ticks, self.n_ticks)
        if not self.keep:
            k_end = min(k_end, self.k + self.record.shape[0])
            self.row0 = self.k
            self.record[:] = np.nan  # a column a tick leaves unwritten reads NaN
        start = self.k
        while True:
            self.apply_changes(self.k)
            k1 = min(k_end, self.changes[0][0]) if self.changes else k_end
            k1 = min(k1, self.k + PIECE)
            self.tapes.fill(self.k, k1)
            run_ticks(self.k, k1, self.robot_side, self.robot, self.operator_side, self.device,
                      self.channel, self.meas, self.record, self.row0)
            self.k = k1
            if self.k >= k_end:
                return self.k - start

    def rows(self, k0: int, k1: int) -> NDArray[np.float64]:
        """The record's rows of ticks ``k0`` to ``k1 - 1`` (those the buffer still holds)."""
        return self.record[k0 - self.row0:k1 - self.row0]

    def apply_changes(self, k: int) -> bool:
        """Apply the object's step changes due by tick ``k`` to the simulated robot; True if one
        was applied (``self.robot`` is then a new bundle)."""
        changed = False
        while self.changes and self.changes[0][0] <= k:
            _, ch = self.changes.pop(0)
            pp = self.robot.pp._replace(**{p: getattr(ch, p) for p in ("K", "B", "n")
                                           if getattr(ch, p) is not None})
            self.robot = self.robot._replace(pp=pp)
            changed = True
        return changed

    def run(
        self, chunk_ticks: int = 5000, progress: Callable[[int], None] | None = None,
        sink: Callable[[NDArray[np.float64]], None] | None = None,
    ) -> RunResult:
        """Run to the end; ``progress(ticks_done)`` is called after each chunk, and
        ``sink(rows)`` with each chunk's rows (without ``keep``, the only place they go).

        The loop is compiled (or loaded from numba's cache) before the clock starts, so
        ``wall_s`` is the simulation's own time.
        """
        self.advance(0)
        t0 = time.perf_counter()
        while self.k < self.n_ticks:
            k0 = self.k
            ran = self.advance(chunk_ticks)
            if sink is not None:
                sink(self.rows(k0, self.k))
            if progress is not None:
                progress(ran)
        wall = time.perf_counter() - t0
        return RunResult(self.scenario, self.record if self.keep else self.record[:0],
                         counters=self.counters(), wall_s=wall)

    def counters(self) -> dict[str, Any]:
        """Counts of what the blocks skipped, dropped or clipped."""
        rs, ch = self.robot_side, self.channel
        return {
            "flexible_method": self.scenario.estimation.flexible.method,
            "inertial_method": self.scenario.estimation.inertial.method,
            **estimator_counters(rs),
            "commands_dropped": _refused(ch.rx_cmd),
            "params_dropped": _refused(ch.rx_par),
            "params_refused": refused_by_reason(ch.rx_par),
            "commands_refused": refused_by_reason(ch.rx_cmd),
            "params_sent": int(rs.send.tx.seq[0]),
            "link_forward": _link_counts(ch.fwd, ch.rx_cmd),
            "link_backward": _link_counts(ch.bwd, ch.rx_par),
            "samples_rejected": samples_rejected(rs.gate),
            "update_energy_J": float(self.operator_side.rendered[Rendered.E_UPDATE]),
            "render_slewed": slewed(self.operator_side),
            "safety": safety_summary(rs.control.safe),
            "sensor_saturated": {name: int(v) for name, v in
                                 zip(SENSOR_NAMES, self.robot.sensors.saturated, strict=True)},
        }


def slewed(op: OperatorSide) -> dict[str, int]:
    """Ticks in which the render's slew limit held the device's finger or handle force back."""
    return {"finger": int(op.slewed[0]), "hand": int(op.slewed[1])}


def samples_rejected(gate: Any) -> dict[str, Any]:
    """The robot side's input gate's count of bad samples: per channel and kind, and totals
    per kind (NaN, infinite, outside the sensor's range)."""
    from mmtele.robot.gate import REJECT_KINDS

    per = {name: {kind: int(v) for kind, v in zip(REJECT_KINDS, row, strict=True)}
           for name, row in zip(SENSOR_NAMES, gate.rejected, strict=True)}
    return {"total": {kind: int(gate.rejected[:, i].sum()) for i, kind in enumerate(REJECT_KINDS)},
            **per}


def refused_by_reason(rx: RxState) -> dict[str, int]:
    """The packets a receiver refused, by reason (only the reasons that occurred)."""
    return {r: v for r, v in rx_counts(rx).items() if r != "accepted" and v}


def _refused(rx: RxState) -> int:
    c = rx_counts(rx)
    return sum(v for r, v in c.items() if r != "accepted")


def _link_counts(st: Any, rx: RxState) -> dict[str, int]:
    c = rx_counts(rx)
    return {"sent": int(st.stat[LinkStat.SENT]), "lost": int(st.stat[LinkStat.LOST]),
            "duplicated": int(st.stat[LinkStat.DUPLICATED]),
            "overflow": int(st.stat[LinkStat.OVERFLOW]),
            "delivered": int(st.stat[LinkStat.DELIVERED]), "accepted": c["accepted"],
            "rejected_duplicate": c["duplicate"], "rejected_out_of_order": c["out_of_order"],
            "rejected_late": c["late"], "lost_to_outage": int(st.stat[LinkStat.OUTAGE])}


def build(sc: Scenario, keep: bool = True) -> Simulation:
    """Assemble a scenario's blocks into a simulation ready to run (``keep``: hold the whole
    record in memory; see :class:`Simulation`). This is mmtele's own plant whatever
    ``robot.backend`` says; :func:`simulate` runs the engine the backend names."""
    return Simulation(sc, keep)


def simulate(sc: Scenario, keep: bool = True) -> Any:
    """The scenario's simulation on the engine its ``robot.backend`` names, ready to
    ``run()``: mmtele's own plant (:func:`build`), or an engine of its own (the registry's
    ``simulation``, MuJoCo's), its extra checked and its rendering chosen first. A backend
    that is not a simulation (a Franka, a recording) is refused in one line: a study's or a
    sweep's run would otherwise run mmtele's plant under its name."""
    from mmtele.backends.registry import load, robot_kind
    from mmtele.errors import ScenarioError
    from mmtele.extras import require_backend

    kind = robot_kind(sc)
    if not kind.simulated:
        raise ScenarioError(f"scenario {sc.name}: robot.backend {kind.name} is not a "
                            "simulation; a study or sweep task simulates (robot.backend: sim "
                            "or mujoco)")
    require_backend(sc)
    if kind.simulation is None:
        return build(sc, keep)
    if kind.before_import is not None:
        load(kind.before_import)()
    return load(kind.simulation)(sc, keep=keep)
