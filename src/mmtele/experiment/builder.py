"""The builder: one scenario in, every block's arrays out, and the run that steps them.

This is the only place that reads a :class:`~mmtele.scenario.Scenario` and turns it into the
blocks' parameters and state. Experiments call :func:`build` and :meth:`Simulation.run`; they
never reach into a block.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy import signal

from mmtele.channel.network import LinkParams, link_draws, link_state
from mmtele.channel.packets import CommandPacket, ParamPacket
from mmtele.estimation.flexible import thesis_flexible_theta0
from mmtele.estimation.flexible_robust import FLEX_METHODS, FLEX_THESIS, flexible_states
from mmtele.estimation.inertial import INERT_METHODS, mass_bias_state
from mmtele.estimation.info_rls import IRConfig
from mmtele.estimation.pipeline import (
    N_SENSOR,
    N_WORK,
    SHIFT_METHODS,
    Estimators,
    Filters,
    RobotSideConfig,
    input_gate,
)
from mmtele.experiment.loop import (
    L_DROPPED_CMD,
    L_DROPPED_PARAM,
    L_PARAM_SEQ_TX,
    N_LINK,
    Config,
    Link,
    Script,
    Sensors,
    run_ticks,
)
from mmtele.experiment.record import COLUMNS, N_COLUMNS
from mmtele.master.architectures import ARCH_MMT, ARCHITECTURES, ArchParams, arch_init
from mmtele.master.device import Dev, HandParams, device_init
from mmtele.master.local_models import RenderParams
from mmtele.master.operator import GripSegment, MotionSegment, script_operator
from mmtele.scenario import (
    GRAVITY,
    LinkConfig,
    ScalarSensorConfig,
    Scenario,
    VectorSensorConfig,
)
from mmtele.signals.filters import design_lowpass
from mmtele.sim.plant import (
    CONTACT_HUNT_CROSSLEY,
    CONTACT_KELVIN_VOIGT,
    PlantParams,
    plant_init,
)

SENSOR_NAMES = (
    "finger_force", "grip_width", "ee_pose_x", "ee_pose_y", "ee_pose_z",
    "ee_twist_x", "ee_twist_y", "ee_twist_z", "wrist_wrench_x", "wrist_wrench_y",
    "wrist_wrench_z",
)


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
    return PlantParams(
        ee_mass=sc.robot.ee_mass, kp=sc.robot.kp, kd=sc.robot.kd_value,
        obj_mass=obj.mass, w0=obj.width,
        contact=CONTACT_KELVIN_VOIGT if c.model == "kelvin_voigt" else CONTACT_HUNT_CROSSLEY,
        K=c.K, B=c.B, n=c.n, shift_free=1.0 if obj.shift else 0.0,
        mu=obj.friction.mu, k_t=obj.friction.stiffness, c_t=obj.friction.damping,
        grip_gain=sc.robot.gripper.gain, grip_speed_max=sc.robot.gripper.speed_max,
        grip_force_max=sc.robot.gripper.force_max,
        g_x=GRAVITY[0], g_y=GRAVITY[1], g_z=GRAVITY[2],
    )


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
    """A built run: the blocks' arrays and the compiled loop that steps them."""

    def __init__(self, sc: Scenario) -> None:
        self.scenario = sc
        n = sc.n_ticks
        h = sc.dt
        op = sc.operator
        traj = script_operator(
            sc.duration, h, np.array(sc.robot.start_position),
            [MotionSegment(m.start, m.duration, m.frequency, m.amplitude, m.phase, m.ramp)
             for m in op.motion],
            op.hold_width,
            [GripSegment(g.start, g.duration, g.frequency, g.amplitude, g.ramp) for g in op.grip],
        )
        self.script = Script(traj.p, traj.v, traj.a, traj.w, traj.wdot)
        self.pp = plant_params(sc)
        self.x = plant_init(self.pp, np.array(sc.robot.start_position), op.hold_width)

        period = sc.ticks(1.0 / sc.estimation.packet_rate)
        arch = ARCHITECTURES[sc.master.architecture]
        period_back = period if arch == ARCH_MMT else 1  # the baselines send forces every tick
        ch = sc.channel
        rng_net = np.random.default_rng([sc.seed, 1])  # a stream of its own: the sensors' stays
        cmd0 = np.zeros(CommandPacket.N_FIELDS)
        cmd0[CommandPacket.SEQ] = -1
        cmd0[CommandPacket.P:CommandPacket.P + 3] = sc.robot.start_position
        cmd0[CommandPacket.W] = op.hold_width
        self.link = Link(
            fwd=link_state(_capacity(sc, ch.forward, 1), int(CommandPacket.N_FIELDS),
                           link_draws(rng_net, n)),
            bwd=link_state(_capacity(sc, ch.backward, period_back), int(ParamPacket.N_FIELDS),
                           link_draws(rng_net, n // period_back + 1)),
            fwd_p=_link_params(sc, ch.forward), bwd_p=_link_params(sc, ch.backward),
            cmd_held=cmd0,
            param_rx=np.zeros(ParamPacket.N_FIELDS),
            counters=np.zeros(N_LINK, dtype=np.int64),
            rx_cmd_last=np.array([-np.inf]), rx_cmd_counts=np.zeros(4, np.int64),
            rx_par_last=np.array([-np.inf]), rx_par_counts=np.zeros(4, np.int64),
            db_last=np.full(5, np.nan), db_tick=np.array([-(10**9)], np.int64),
            fade=np.zeros(1), po_energy=np.zeros(2),
        )

        rows = np.array(_sensor_rows(sc))
        decim = np.rint((1.0 / h) / rows[:, 0]).astype(np.int64)
        latency = np.rint(rows[:, 1] / h).astype(np.int64)
        rng = np.random.default_rng(sc.seed)
        self.sensors = Sensors(
            hist=np.zeros((int(latency.max()) + 1, N_SENSOR)), decim=decim, latency=latency,
            sigma=rows[:, 2].copy(), bias=rows[:, 3].copy(), resolution=rows[:, 4].copy(),
            lo=rows[:, 5].copy(), hi=rows[:, 6].copy(),
            noise=rng.standard_normal((n, N_SENSOR)),
            held=np.zeros(N_SENSOR), saturated=np.zeros(N_SENSOR, dtype=np.int64),
        )

        self.gate = input_gate(rows[:, 5], rows[:, 6])
        sos = design_lowpass(sc.signals.cutoff, 1.0 / h, sc.signals.order)
        n_sec = sos.shape[0]
        self.filters = Filters(
            sos=sos, zi=np.ascontiguousarray(signal.sosfilt_zi(sos)),
            z_meas=np.zeros((N_SENSOR, n_sec, 2)), z_rate=np.zeros((4, n_sec, 2)),
            z_force=np.zeros((5, n_sec, 2)), d_prev=np.zeros(4), work=np.zeros(N_WORK),
        )

        fe = sc.estimation.flexible
        ie = sc.estimation.inertial
        w0 = fe.width if fe.width is not None else sc.object.width
        flex_method = FLEX_METHODS[fe.method]
        sigma_f = fe.noise if fe.noise is not None else max(sc.sensors.finger_force.noise, 1e-6)
        sigma_i = ie.noise if ie.noise is not None else max(max(sc.sensors.wrist_wrench.noise),
                                                            1e-6)
        st1, st2 = flexible_states(
            flex_method if flex_method != FLEX_THESIS else FLEX_METHODS["gauss_newton"],
            fe.K0, fe.B0, min(max(fe.n0, fe.n_range[0]), fe.n_range[1]), sigma_f, fe.P0,
            fe.n_range, w0 if fe.refine_width else None)
        self.est = Estimators(
            flex_theta=thesis_flexible_theta0(fe.K0, fe.B0, fe.n0),
            flex_P=fe.P0 * np.eye(3), flex_phi=np.zeros(3),
            flex_counts=np.zeros(2, dtype=np.int64),
            inert_m=np.full(3, ie.m0), inert_P=np.full(3, ie.P0),
            inert_counts=np.zeros((3, 2), dtype=np.int64), g_W=np.array(GRAVITY),
            flex_st1=st1, flex_st2=st2,
            inert_st=mass_bias_state(ie.m0, sigma_i, ie.P0, ie.bias, ie.m_max),
        )

        def core(c: Any, lam: float, sigma: float, step_max: float,
                 detect: bool = True) -> IRConfig:
            return IRConfig(lam=lam, sigma2=sigma * sigma, tol=c.tol, dead_zone=c.dead_zone,
                            step_max=step_max, tol_step=c.tol_step,
                            reset_threshold=c.reset_threshold if detect else np.inf)
        self.cfg = Config(h=h, packet_period=period, max_age=ch.max_age / h,
                          deadband=ch.deadband or 0.0, keepalive=max(1, sc.ticks(ch.keepalive)),
                          link_timeout=sc.link_timeout, fade_time=sc.master.fade_time,
                          hand_mode=1 if sc.master.operator == "hand" else 0, arch=arch)
        hc = sc.master.hand
        self.hp = HandParams(handle_mass=hc.handle_mass, K_h=hc.stiffness, B_h=hc.damping,
                             grip_mass=hc.grip_mass, K_g=hc.grip_stiffness, B_g=hc.grip_damping,
                             I_h=hc.correction, I_g=hc.grip_correction,
                             k_c=hc.coupling_stiffness, b_c=hc.coupling_damping,
                             rate=hc.update_rate, unsure=hc.unsure_rate)
        self.dev = device_init(np.array(sc.robot.start_position), op.hold_width)
        m = sc.master
        self.ap = ArchParams(dfr_damping_hand=m.dfr.damping_hand,
                             dfr_damping_grip=m.dfr.damping_grip,
                             wave_b_hand=m.wave.hand_impedance, wave_b_grip=m.wave.grip_impedance,
                             reflect_alpha=_first_order_alpha(m.dfr.force_cutoff, h),
                             grip_gain=sc.robot.gripper.gain,
                             wave_alpha=_first_order_alpha(m.wave.filter, h),
                             kp=sc.robot.kp, kd=sc.robot.kd_value,
                             wave_d_grip=m.wave.grip_damping,
                             grip_force_scale=m.grip_force_scale,
                             hand_force_scale=m.hand_force_scale)
        self.ast = arch_init(np.array(sc.robot.start_position), op.hold_width)
        self.rcfg = RobotSideConfig(
            h=h, flex_lam=fe.forgetting, flex_w0=w0, inert_lam=ie.forgetting,
            force_stages=sc.signals.force_stages, flex_method=flex_method,
            inert_method=INERT_METHODS[ie.method],
            flex_cfg1=core(fe, fe.forgetting, sigma_f, fe.step_max),
            # stage 2 of double_stage regresses ln F, whose residual mixes noise and the model's
            # curvature: stage 1, on F itself, does the change detection for both
            flex_cfg2=core(fe, fe.forgetting, sigma_f / 10.0, fe.step_max, detect=False),
            inert_cfg=core(ie, ie.forgetting, sigma_i, np.inf),
            accel_gate=ie.accel_gate, shift_compensation=SHIFT_METHODS[fe.shift_compensation_used],
        )
        self.rp = RenderParams(
            grip_force_scale=m.grip_force_scale, hand_force_scale=m.hand_force_scale,
            grip_force_limit=m.grip_force_limit, hand_force_limit=m.hand_force_limit,
            g_x=GRAVITY[0], g_y=GRAVITY[1], g_z=GRAVITY[2],
        )
        self.record = np.full((n, N_COLUMNS), np.nan)
        self.k = 0
        self.changes = sorted((sc.ticks(ch.at), ch) for ch in sc.object.changes)

    @property
    def n_ticks(self) -> int:
        return self.record.shape[0]

    def advance(self, n_ticks: int) -> int:
        """Run up to ``n_ticks`` more ticks; returns how many ran. A step change of the object
        (``object.changes``) takes effect at the start of its tick."""
        k_end = min(self.k + n_ticks, self.n_ticks)
        start = self.k
        while True:
            while self.changes and self.changes[0][0] <= self.k:
                _, ch = self.changes.pop(0)
                self.pp = self.pp._replace(**{p: getattr(ch, p) for p in ("K", "B", "n")
                                              if getattr(ch, p) is not None})
            k1 = min(k_end, self.changes[0][0]) if self.changes else k_end
            run_ticks(self.k, k1, self.cfg, self.script, self.link, self.x, self.pp,
                      self.sensors, self.rcfg, self.gate, self.filters, self.est, self.rp,
                      self.dev, self.hp, self.ap, self.ast, self.record)
            self.k = k1
            if self.k >= k_end:
                return self.k - start

    def run(
        self, chunk_ticks: int = 5000, progress: Callable[[int], None] | None = None
    ) -> RunResult:
        """Run to the end; ``progress(ticks_done)`` is called after each chunk.

        The loop is compiled (or loaded from numba's cache) before the clock starts, so
        ``wall_s`` is the simulation's own time.
        """
        self.advance(0)
        t0 = time.perf_counter()
        while self.k < self.n_ticks:
            ran = self.advance(chunk_ticks)
            if progress is not None:
                progress(ran)
        wall = time.perf_counter() - t0
        return RunResult(self.scenario, self.record, counters=self.counters(), wall_s=wall)

    def counters(self) -> dict[str, Any]:
        """Counts of what the blocks skipped, dropped or clipped."""
        c = self.link.counters
        return {
            "flexible_method": self.scenario.estimation.flexible.method,
            "inertial_method": self.scenario.estimation.inertial.method,
            "flexible_resets": int(self.est.flex_st1.counts[3]),
            "inertial_resets": int(self.est.inert_st.counts[3]),
            "flexible_used": int(self.est.flex_counts[0]),
            "flexible_skipped": int(self.est.flex_counts[1]),
            "inertial_used": [int(v) for v in self.est.inert_counts[:, 0]],
            "inertial_skipped": [int(v) for v in self.est.inert_counts[:, 1]],
            "commands_dropped": int(c[L_DROPPED_CMD]),
            "params_dropped": int(c[L_DROPPED_PARAM]),
            "params_sent": int(c[L_PARAM_SEQ_TX]),
            "link_forward": _link_counts(self.link.fwd, self.link.rx_cmd_counts),
            "link_backward": _link_counts(self.link.bwd, self.link.rx_par_counts),
            "samples_rejected": {name: int(v) for name, v in
                                 zip(SENSOR_NAMES, self.gate.rejected, strict=True)},
            "update_energy_J": float(self.dev[Dev.E_UPDATE]),
            "sensor_saturated": {name: int(v) for name, v in
                                 zip(SENSOR_NAMES, self.sensors.saturated, strict=True)},
        }


def _link_counts(st: Any, rx: Any) -> dict[str, int]:
    from mmtele.channel.network import LinkStat

    return {"sent": int(st.stat[LinkStat.SENT]), "lost": int(st.stat[LinkStat.LOST]),
            "duplicated": int(st.stat[LinkStat.DUPLICATED]),
            "overflow": int(st.stat[LinkStat.OVERFLOW]),
            "delivered": int(st.stat[LinkStat.DELIVERED]), "accepted": int(rx[0]),
            "rejected_duplicate": int(rx[1]), "rejected_out_of_order": int(rx[2]),
            "rejected_late": int(rx[3]), "lost_to_outage": int(st.stat[LinkStat.OUTAGE])}


def build(sc: Scenario) -> Simulation:
    """Assemble a scenario's blocks into a simulation ready to run."""
    return Simulation(sc)
