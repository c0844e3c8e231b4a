"""The robot side's processing, one tick: filters, then both estimators.

Ports (one call per tick ``k``):

- input ``y_meas``, shape (N_SENSOR,): finger-1 force [N], grip width [m], end-effector position
  [m] (3) and velocity [m/s] (3), wrist force [N] (3), in that order (:data:`S_F1` ...);
- output ``out``, shape (N_OUT,), layout :class:`RobotOut`: the filtered signals, the a-priori
  predictions of both estimators, and the current parameters.

Bad samples: a measurement that is NaN, infinite or outside its sensor's range is not fed to the
filters; the channel's last good value is held in its place and the sample is counted in
``InputGate.rejected``. Until every channel has delivered one good sample the tick does nothing
but count, and its outputs are NaN; the filters then start at rest on that first good set.

The filter chain is the thesis's (its Appendix C.2): every measured channel low-passed; the
acceleration and the width rate as low-pass(d/dt(low-pass(.))); the wrist force through
``force_stages`` low-pass stages (two match the acceleration's lag). A tick may span more than
one of the robot's cycles (a live side that fell behind its robot; the caller says so with
:func:`note_span`): the rates are then per unit of the robot's time, not per tick. Each
estimator predicts
with its current estimate before it updates, so the predictions are honest one-step-ahead
forecasts.

The robot side's step (:mod:`mmtele.robot.side`) calls it every tick, in the simulation and live
alike, and an offline replay of a recording calls it over the recorded measurements;
``benchmarks/run.py`` times it.
"""

from __future__ import annotations

import math
from enum import IntEnum
from typing import NamedTuple

import numpy as np
from numba import njit
from numpy.typing import NDArray

from mmtele.estimation.flexible import (
    flexible_theta_to_physical,
    thesis_flexible_predict,
    thesis_flexible_step,
)
from mmtele.estimation.flexible_robust import (
    FLEX_DOUBLE_STAGE,
    FLEX_GAUSS_NEWTON,
    FLEX_KELVIN_VOIGT,
    FLEX_RELAXING,
    FLEX_SELECT,
    FLEX_THESIS,
    WW_SIZE,
    flexible_contact_model,
    gn_width,
    gn_width_flags,
    gn_width_floor,
    gn_width_hold,
    gn_width_std,
    robust_flexible_confidence,
    robust_flexible_physical,
    robust_flexible_predict,
    robust_flexible_step,
    settled_flags,
    width_misfit,
)
from mmtele.estimation.inertial import (
    INERT_THESIS,
    mass_bias_predict,
    mass_bias_step,
    mass_settled_flags,
    thesis_inertial_step,
)
from mmtele.estimation.info_rls import IRConfig, IRState, ir_flag_mask, ir_sigma2, ir_std
from mmtele.estimation.relaxing import (
    RelaxBank,
    relax_confidence,
    relax_frozen_predict,
    relax_physical,
    relax_predict,
    relax_step,
)
from mmtele.estimation.selection import select_add, select_chosen, select_evidence
from mmtele.models.contact import (
    CONTACT_HUNT_CROSSLEY,
    CONTACT_KELVIN_VOIGT,
    CONTACT_RELAXING,
    contact_force,
)
from mmtele.robot.gate import InputGate, gate_step
from mmtele.seam import N_SENSOR, S_F1, S_F_WRIST, S_V, S_W
from mmtele.signals.differentiate import diff_bank_step
from mmtele.signals.filters import sos_bank_step


class RobotOut(IntEnum):
    """Index of each entry of the robot side's output, shape (N_OUT,)."""

    F1_FILT = 0  # filtered finger-1 force [N]
    W_FILT = 1  # filtered grip width [m]
    A_FILT = 2  # filtered end-effector acceleration [m/s^2], 3 entries
    F_WRIST_FILT = 5  # wrist force as the inertial estimator sees it [N], 3 entries
    X_PEN = 8  # penetration the flexible estimator uses [m]
    XDOT_PEN = 9  # its rate [m/s]
    F1_HAT = 10  # a-priori prediction of the finger force [N]
    F_WRIST_HAT = 11  # a-priori prediction of the wrist force [N], 3 entries
    K = 14  # stiffness [N/m^n]
    B = 15  # damping [N s/m^(n+1)]
    N_EXP = 16  # exponent [-]
    M = 17  # mass per axis [kg], 3 entries
    W0 = 20  # object width the flexible estimator uses [m]
    STD_K = 21  # standard deviations from the window's information (NaN: thesis methods)
    STD_B = 22
    STD_N = 23
    STD_M = 24
    FLEX_FLAGS = 25  # identifiable bits: K, B, n, w0, (relaxing) k_r, tau_r (-1: not assessed)
    INERT_FLAGS = 26  # m, b_x, b_y, b_z (-1: not assessed)
    BIAS = 27  # estimated wrist-force bias [N], 3 entries
    STD_W0 = 30  # the estimated width's standard deviation [m] (NaN: the width is fixed)
    K_R = 31  # the relaxing branch's stiffness [N/m] (NaN: the model has none)
    TAU_R = 32  # its time constant [s]
    STD_K_R = 33  # their standard deviations [N/m], [s]
    STD_TAU_R = 34
    MODEL = 35  # the contact model the flexible parameters belong to (mmtele.models.contact)
    EVIDENCE = 36  # select: each class's share of the last stretch it predicted, frozen (3)
    N_OUT = 39


N_OUT = int(RobotOut.N_OUT)
SHIFT_NONE = 0
SHIFT_WRIST = 1
SHIFT_INERTIAL = 2
SHIFT_METHODS = {"none": SHIFT_NONE, "wrist": SHIFT_WRIST, "inertial": SHIFT_INERTIAL}
_W_FILT = 0  # work array layout: filtered measurements (N_SENSOR)
_W_DIN = N_SENSOR  # differentiator input (4)
_W_DOUT = N_SENSOR + 4  # differentiator output (4)
_W_DFILT = N_SENSOR + 8  # filtered rates (4)
_W_FIN = N_SENSOR + 12  # wrist force (3), finger force, width into their second stage
_W_FFILT = N_SENSOR + 17  # and out of it (5)
_W_CLEAN = N_SENSOR + 22  # measurements after the input gate (N_SENSOR)
N_WORK = 2 * N_SENSOR + 22
W_CLEAN = _W_CLEAN  # where the gated measurements sit in Filters.work, for the baselines
SPAN_NOW = 0  # Filters.span layout: this tick's span [the robot's cycles, 1 unless it ran ahead]
SPAN_FILT = 1  # the spans through the measurements' low-pass
SPAN_SEEN = 2  # 1 once a tick spanned other than one cycle (until then the rates are per tick)
SPAN_LAST = 3  # the last measurement's stamp [s, the robot's clock; NaN: none yet]
N_SPAN = 4


class Filters(NamedTuple):
    """Filter coefficients and state."""

    sos: NDArray[np.float64]  # (n_sections, 6)
    zi: NDArray[np.float64]  # unit-step steady state, (n_sections, 2)
    z_meas: NDArray[np.float64]  # (N_SENSOR, n_sections, 2)
    z_rate: NDArray[np.float64]  # (4, n_sections, 2): acceleration (3) and width rate
    z_force: NDArray[np.float64]  # (5, n_sections, 2): second stage of wrist force, F1, width
    d_prev: NDArray[np.float64]  # (4,)
    work: NDArray[np.float64]  # (N_WORK,) scratch
    span: NDArray[np.float64]  # (N_SPAN,): the ticks' spans in the robot's cycles (SPAN_NOW ...)
    z_span: NDArray[np.float64]  # (1, n_sections, 2): their low-pass


class Estimators(NamedTuple):
    """State of both estimators: the thesis's and the robust ones (only the selected runs)."""

    flex_theta: NDArray[np.float64]  # thesis: [ln K, B/K, n]
    flex_P: NDArray[np.float64]  # thesis: (3, 3)
    flex_phi: NDArray[np.float64]  # thesis: (3,) scratch
    flex_counts: NDArray[np.int64]  # thesis: [used, skipped]
    inert_m: NDArray[np.float64]  # thesis: (3,) [kg]
    inert_P: NDArray[np.float64]  # thesis: (3,)
    inert_counts: NDArray[np.int64]  # thesis: (3, 2)
    g_W: NDArray[np.float64]  # (3,) [m/s^2]
    flex_st1: IRState  # robust flexible, stage 1 (the only one but for double_stage)
    flex_st2: IRState  # robust flexible, stage 2 of double_stage
    inert_st: IRState  # robust inertial: [m(, b_x, b_y, b_z)]
    width_watch: NDArray[np.float64]  # (WW_SIZE + 6,): the window, then scratch for its flags
    flex_bank: RelaxBank  # relaxing: one member per time constant of relax_taus
    relax_br: NDArray[np.float64]  # relaxing: the members' memories and the estimate (M_SIZE,)
    relax_taus: NDArray[np.float64]  # relaxing: the members' time constants [s]
    flex_kv: IRState  # select: Kelvin-Voigt [k, b]
    kv_watch: NDArray[np.float64]  # select: Kelvin-Voigt's settling watch (like width_watch)
    mass_watch: NDArray[np.float64]  # mass_bias: the mass's settling watch (MW_SIZE,)
    select: NDArray[np.float64]  # select: the evidence and the choice (selection.select_state)
    select_rows: NDArray[np.float64]  # select: each class's outputs this tick (3, N_ROW)
    select_frozen: NDArray[np.float64]  # select: each class's K, B, n, k_r, tau_r frozen (3, 5)
    select_fhat: NDArray[np.float64]  # select: scratch, the frozen predictions (3,)
    select_counts: NDArray[np.int64]  # select: scratch, the other classes' sample counts (2,)


class RobotTickConfig(NamedTuple):
    h: float  # step [s]
    flex_lam: float  # forgetting factor of the thesis flexible estimator
    flex_w0: float  # object width the flexible estimator assumes [m]
    inert_lam: float  # forgetting factor of the thesis inertial estimator
    force_stages: int  # low-pass stages on the wrist force (1 or 2)
    flex_method: int  # FLEX_THESIS, FLEX_GAUSS_NEWTON, FLEX_DOUBLE_STAGE, FLEX_KELVIN_VOIGT,
    # FLEX_RELAXING
    inert_method: int  # INERT_THESIS or INERT_MASS_BIAS
    flex_cfg1: IRConfig
    flex_cfg2: IRConfig
    inert_cfg: IRConfig
    accel_gate: float  # mass_bias: accelerations below this are taken as zero [m/s^2]
    shift_compensation: int  # SHIFT_NONE, SHIFT_WRIST or SHIFT_INERTIAL
    inert_start: int = 0  # ticks before which the inertial estimator predicts only (a support)
    # the relaxing bank's members' core: flex_cfg1 with the forgetting per update (one tick in
    # relaxing.BANK_EVERY)
    relax_cfg: IRConfig = IRConfig(lam=1.0, sigma2=1.0, tol=0.05, dead_zone=0.0)


@njit(cache=True)
def _start_at_rest(z: NDArray[np.float64], zi: NDArray[np.float64],
                   x: NDArray[np.float64]) -> None:
    for ch in range(x.shape[0]):
        for s in range(zi.shape[0]):
            z[ch, s, 0] = zi[s, 0] * x[ch]
            z[ch, s, 1] = zi[s, 1] * x[ch]


@njit(cache=True)
def note_span(span: NDArray[np.float64], stamp: float, h: float) -> None:
    """This tick's span from its measurement's ``stamp`` [s, the robot's clock] and the last
    one's: the robot's cycles of ``h`` [s] between them, at least one (a tick that found no new
    state spans nothing new, and its rates are zero anyway)."""
    last = span[SPAN_LAST]
    if math.isfinite(last) and math.isfinite(stamp):
        span[SPAN_NOW] = max(1.0, float(round((stamp - last) / h)))  # s_k = (t_k - t_k-1) / h
    span[SPAN_LAST] = stamp


@njit(cache=True, inline="always")
def _per_robot_time(filters: Filters, d_out: NDArray[np.float64]) -> None:
    """The rates ``d_out`` (d/dk of the low-passed signals, over ``h``) per unit of the robot's
    time once a tick has spanned more than one cycle: divided by the spans through the same
    low-pass, d/dk of the low-passed time. The ratio of two derivatives through one linear
    filter is exact for a constant rate whatever the spans; dividing each tick by its own span
    is not (spans of 1 and 2 cycles, a quarter of them 2, leave a rate 9 % high). Nothing
    changes while every tick has spanned one cycle, as in the simulation."""
    sp = filters.span
    if sp[SPAN_SEEN] == 0.0:
        if sp[SPAN_NOW] == 1.0:
            return
        sp[SPAN_SEEN] = 1.0
        sp[SPAN_FILT] = 1.0  # every span so far was one: the low-pass at rest there
        _start_at_rest(filters.z_span, filters.zi, sp[SPAN_FILT:SPAN_FILT + 1])
    sos_bank_step(filters.sos, filters.z_span, sp[SPAN_NOW:SPAN_NOW + 1],
                  sp[SPAN_FILT:SPAN_FILT + 1])
    ds = sp[SPAN_FILT]  # = d/dk of the low-passed time, over h
    for i in range(d_out.shape[0]):
        d_out[i] /= ds  # dx/dt = (dx/dk) / (dt/dk)


@njit(cache=True, inline="always")
def _filter_step(filters: Filters, cfg: RobotTickConfig, clean: NDArray[np.float64],
                 first: bool) -> None:
    """The gated samples through the low-pass bank, the differentiators and (two stages) the
    force's second stage, into the filters' work rows."""
    w = filters.work
    y_filt = w[_W_FILT:_W_FILT + N_SENSOR]
    d_in = w[_W_DIN:_W_DIN + 4]
    d_out = w[_W_DOUT:_W_DOUT + 4]
    d_filt = w[_W_DFILT:_W_DFILT + 4]
    f_in = w[_W_FIN:_W_FIN + 5]
    f_all = w[_W_FFILT:_W_FFILT + 5]
    if first:
        _start_at_rest(filters.z_meas, filters.zi, clean)
    sos_bank_step(filters.sos, filters.z_meas, clean, y_filt)
    for i in range(3):
        d_in[i] = y_filt[S_V + i]
        f_in[i] = y_filt[S_F_WRIST + i]
    f_in[3] = y_filt[S_F1]
    f_in[4] = y_filt[S_W]
    d_in[3] = y_filt[S_W]
    if first:
        filters.d_prev[:] = d_in
    diff_bank_step(filters.d_prev, d_in, cfg.h, d_out)  # d/dk of the filtered signals, over h
    _per_robot_time(filters, d_out)  # d/dt when the ticks' spans differ
    sos_bank_step(filters.sos, filters.z_rate, d_out, d_filt)
    if cfg.force_stages == 2:
        if first:
            _start_at_rest(filters.z_force, filters.zi, f_in)
        sos_bank_step(filters.sos, filters.z_force, f_in, f_all)
    else:
        f_all[:] = f_in


@njit(cache=True, inline="always")
def _penetration(cfg: RobotTickConfig, est: Estimators, y_filt: NDArray[np.float64],
                 f_all: NDArray[np.float64],
                 d_filt: NDArray[np.float64]) -> tuple[float, float, float, float, float]:
    """The flexible estimator's inputs: the width and finger force it uses, the object width
    w0, the penetration x = (w0 - w) / 2 and its rate; the finger force without the object's
    shift load."""
    fm = cfg.flex_method
    # the robust methods take force and width through the same two stages as the width rate,
    # so that all three regressors carry the same lag; the thesis's method takes one stage
    matched = fm != FLEX_THESIS and cfg.force_stages == 2
    w_used = f_all[4] if matched else y_filt[S_W]
    F1 = f_all[3] if matched else y_filt[S_F1]
    if fm == FLEX_GAUSS_NEWTON:  # an estimated width stays above the grip while in contact
        gn_width_floor(est.flex_st1, cfg.flex_cfg1, w_used, F1)
        gn_width_hold(est.flex_st1, est.width_watch)  # and moves only while it is excited
    w0 = cfg.flex_w0 if fm != FLEX_GAUSS_NEWTON else gn_width(est.flex_st1, cfg.flex_w0)
    x_pen = 0.5 * (w0 - w_used)
    xdot_pen = -0.5 * d_filt[3]
    # the object's shift under acceleration along the closing axis (y) loads finger 1 by
    # (F1 - F2)/2 = -m a_y/2 beyond the grip; remove it so the contact model sees the grip alone
    if cfg.shift_compensation == SHIFT_WRIST:
        F1 += 0.5 * f_all[1]  # F2 - F1 = f_wrist_y, measured
    elif cfg.shift_compensation == SHIFT_INERTIAL:
        m_now = est.inert_st.theta_s[0] * est.inert_st.s[0] if cfg.inert_method != INERT_THESIS \
            else est.inert_m[1]
        F1 += 0.5 * m_now * d_filt[1]  # F2 - F1 = m a_y, modelled
    return w_used, F1, w0, x_pen, xdot_pen


@njit(cache=True, inline="always")
def _thesis_flexible(cfg: RobotTickConfig, est: Estimators, x_pen: float, xdot_pen: float,
                     F1: float, out: NDArray[np.float64]) -> tuple[float, float, float]:
    """The thesis's flexible RLS: predict, step, and its K, B, n (no deviations, no flags)."""
    out[RobotOut.F1_HAT] = thesis_flexible_predict(est.flex_theta, x_pen, xdot_pen)
    thesis_flexible_step(est.flex_theta, est.flex_P, est.flex_phi, est.flex_counts,
                         x_pen, xdot_pen, F1, cfg.flex_lam)
    K, B, n = flexible_theta_to_physical(est.flex_theta)
    out[RobotOut.STD_K] = np.nan
    out[RobotOut.STD_B] = np.nan
    out[RobotOut.STD_N] = np.nan
    out[RobotOut.STD_W0] = np.nan
    out[RobotOut.FLEX_FLAGS] = -1
    return K, B, n


@njit(cache=True, inline="always")
def _robust_flexible(cfg: RobotTickConfig, fm: int, st1: IRState, st2: IRState,
                     ww: NDArray[np.float64], counts: NDArray[np.int64], x_pen: float,
                     xdot_pen: float, F1: float, w0: float,
                     out: NDArray[np.float64]) -> tuple[float, float, float]:
    """A robust flexible method ``fm`` on its states ``st1``, ``st2`` and settling watch ``ww``:
    predict, step (counted in ``counts``), its K, B, n, their deviations and flags."""
    out[RobotOut.F1_HAT] = robust_flexible_predict(fm, st1, st2, x_pen, xdot_pen)
    if robust_flexible_step(fm, st1, st2, cfg.flex_cfg1, cfg.flex_cfg2, x_pen, xdot_pen, F1):
        counts[0] += 1
    else:
        counts[1] += 1
    K, B, n = robust_flexible_physical(fm, st1, st2)
    std_K, std_B, std_n, flags = robust_flexible_confidence(fm, st1, st2, K)
    out[RobotOut.STD_K] = std_K
    out[RobotOut.STD_B] = std_B
    out[RobotOut.STD_N] = std_n
    std_w0 = gn_width_std(st1) if fm == FLEX_GAUSS_NEWTON else np.nan
    ww_theta = ww[WW_SIZE:WW_SIZE + 3]
    ww_std = ww[WW_SIZE + 3:WW_SIZE + 6]
    if math.isfinite(std_w0):  # the width estimated: its flags need excitation, settling
        ww_theta[0], ww_theta[1], ww_theta[2] = math.log(K), n, w0
        ww_std[0], ww_std[1], ww_std[2] = std_K / K, std_n, std_w0
        e = F1 - out[RobotOut.F1_HAT]  # the a-priori error, normalised by the noise
        flags = gn_width_flags(ww, cfg.flex_cfg1.lam, x_pen,
                               e * e / cfg.flex_cfg1.sigma2, ww_theta, ww_std, flags)
        std_w0 *= math.sqrt(width_misfit(ww))  # the misfit's, not the sensor's
        # with n free down to 0.5, a wrong width settles along the ridge with K and n within
        # its own deviation (native, from 61 mm: 0.57 mm off, 0.07 mm deviation, after 25 s
        # of squeezing): none of them is claimed while the width is estimated
        flags = 0
    elif K > 0.0:  # the width known: each bit needs its estimate settled
        ww_theta[0], ww_theta[1], ww_theta[2] = math.log(K), n, B / K
        # settled at the sensor's noise: a model that fits the object moves at the rate
        # that noise moves it; one that does not (Kelvin-Voigt on a Hunt-Crossley contact)
        # moves with the squeeze's phase, within the deviations its own misfit widens
        r1 = math.sqrt(cfg.flex_cfg1.sigma2 / ir_sigma2(st1, cfg.flex_cfg1))
        r2 = math.sqrt(cfg.flex_cfg2.sigma2 / ir_sigma2(st2, cfg.flex_cfg2)) \
            if fm == FLEX_DOUBLE_STAGE else r1
        ww_std[0], ww_std[1], ww_std[2] = r2 * std_K / K, r2 * std_n, r1 * std_B / K
        flags = settled_flags(ww, cfg.flex_cfg1.lam, ww_theta, ww_std, flags,
                              int(st1.counts[3]))
    out[RobotOut.STD_W0] = std_w0
    out[RobotOut.FLEX_FLAGS] = flags
    return K, B, n


@njit(cache=True, inline="always")
def _relaxing_flexible(cfg: RobotTickConfig, est: Estimators, counts: NDArray[np.int64],
                       x_pen: float, xdot_pen: float, F1: float,
                       out: NDArray[np.float64]) -> tuple[float, float, float]:
    """The relaxing contact's bank: predict, step (which advances the branches' memories), its
    K, B, n, the branch's k_r and tau_r, their deviations and flags (bits 0 K, 1 B, 2 n, 4 k_r,
    5 tau_r)."""
    bank, br, taus = est.flex_bank, est.relax_br, est.relax_taus
    out[RobotOut.F1_HAT] = relax_predict(bank, br, x_pen, xdot_pen)
    if relax_step(bank, cfg.relax_cfg, br, taus, x_pen, xdot_pen, F1, cfg.h):
        counts[0] += 1
    else:
        counts[1] += 1
    K, B, n, k_r, tau_r = relax_physical(br)
    std_K, std_B, std_n, std_k, std_tau, flags = relax_confidence(bank, cfg.relax_cfg, br,
                                                                  taus.shape[0])
    out[RobotOut.STD_K] = std_K
    out[RobotOut.STD_B] = std_B
    out[RobotOut.STD_N] = std_n
    out[RobotOut.STD_W0] = np.nan
    out[RobotOut.K_R] = k_r
    out[RobotOut.TAU_R] = tau_r
    out[RobotOut.STD_K_R] = std_k
    out[RobotOut.STD_TAU_R] = std_tau
    out[RobotOut.FLEX_FLAGS] = flags
    return K, B, n


_ROW = tuple(int(f) for f in (RobotOut.F1_HAT, RobotOut.STD_K, RobotOut.STD_B, RobotOut.STD_N,
                              RobotOut.FLEX_FLAGS, RobotOut.STD_W0, RobotOut.K_R, RobotOut.TAU_R,
                              RobotOut.STD_K_R, RobotOut.STD_TAU_R))
"""The outputs select keeps per class (Estimators.select_rows), then K, B, n."""
N_ROW = len(_ROW) + 3


@njit(cache=True, inline="always")
def _keep_row(out: NDArray[np.float64], row: NDArray[np.float64], K: float, B: float,
              n: float) -> None:
    for i in range(len(_ROW)):
        row[i] = out[_ROW[i]]
    row[N_ROW - 3], row[N_ROW - 2], row[N_ROW - 1] = K, B, n


@njit(cache=True, inline="always")
def _frozen_predict(est: Estimators, x: float, xdot: float, f_hat: NDArray[np.float64]) -> None:
    """Each class's force [N] at ``(x, xdot)`` with its parameters frozen at the stretch's start
    (``est.select_frozen``: per class K, B, n, k_r, tau_r)."""
    fz = est.select_frozen
    f_hat[CONTACT_HUNT_CROSSLEY] = contact_force(CONTACT_HUNT_CROSSLEY, x, xdot, fz[0, 0],
                                                 fz[0, 1], fz[0, 2])
    f_hat[CONTACT_KELVIN_VOIGT] = contact_force(CONTACT_KELVIN_VOIGT, x, xdot, fz[1, 0],
                                                fz[1, 1], 1.0)
    f_hat[CONTACT_RELAXING] = relax_frozen_predict(est.relax_br, est.relax_taus, fz[2, 0],
                                                   fz[2, 1], fz[2, 2], fz[2, 3], fz[2, 4], x,
                                                   xdot)


@njit(cache=True, inline="always")
def _select_flexible(cfg: RobotTickConfig, est: Estimators, x_pen: float, xdot_pen: float,
                     F1: float, w0: float, out: NDArray[np.float64]) -> tuple[float, float, float]:
    """The contact model chosen by evidence (:mod:`mmtele.estimation.selection`): Hunt-Crossley
    (Gauss-Newton), Kelvin-Voigt and the relaxing bank over the same sample, each class's
    frozen prediction scored, and the chosen class's outputs; each class's last share of a
    stretch predicted into ``out[EVIDENCE:]``."""
    rows, scratch = est.select_rows, est.select_counts
    K, B, n = _robust_flexible(cfg, FLEX_GAUSS_NEWTON, est.flex_st1, est.flex_st2,
                               est.width_watch, est.flex_counts, x_pen, xdot_pen, F1, w0, out)
    _keep_row(out, rows[CONTACT_HUNT_CROSSLEY], K, B, n)
    out[RobotOut.K_R] = np.nan  # Hunt-Crossley and Kelvin-Voigt have no branch
    out[RobotOut.TAU_R] = np.nan
    out[RobotOut.STD_K_R] = np.nan
    out[RobotOut.STD_TAU_R] = np.nan
    rows[CONTACT_HUNT_CROSSLEY, 6:10] = np.nan
    K, B, n = _robust_flexible(cfg, FLEX_KELVIN_VOIGT, est.flex_kv, est.flex_st2, est.kv_watch,
                               scratch, x_pen, xdot_pen, F1, w0, out)
    _keep_row(out, rows[CONTACT_KELVIN_VOIGT], K, B, n)
    rows[CONTACT_KELVIN_VOIGT, 6:10] = np.nan
    K, B, n = _relaxing_flexible(cfg, est, scratch, x_pen, xdot_pen, F1, out)
    _keep_row(out, rows[CONTACT_RELAXING], K, B, n)
    f_hat = est.select_fhat
    sel = est.select
    fresh = not math.isfinite(est.select_frozen[0, 0])
    if not fresh and math.isfinite(x_pen) and x_pen > 0.0:
        _frozen_predict(est, x_pen, xdot_pen, f_hat)
        fresh = select_add(sel, F1, f_hat, ir_sigma2(est.flex_st1, cfg.flex_cfg1))
    if fresh:  # a stretch starts: every class's parameters frozen as they are now
        for c in range(3):
            r = rows[c]
            fz = est.select_frozen[c]
            fz[0], fz[1], fz[2] = r[N_ROW - 3], r[N_ROW - 2], r[N_ROW - 1]
            fz[3], fz[4] = r[6], r[7]  # k_r, tau_r (NaN but for the relaxing class)
    c = select_chosen(sel)
    r = rows[c]
    for i in range(len(_ROW)):
        out[_ROW[i]] = r[i]
    # the branch goes out whichever class is in use, so that the operator side's local branch
    # has followed the penetration all along when the relaxing class is chosen: it renders
    # the branch's force only while that class is in use
    for i in range(6, 10):
        out[_ROW[i]] = rows[CONTACT_RELAXING, i]
    for i in range(3):
        out[RobotOut.EVIDENCE + i] = select_evidence(sel, i)
    out[RobotOut.MODEL] = c
    return r[N_ROW - 3], r[N_ROW - 2], r[N_ROW - 1]


@njit(cache=True, inline="always")
def _inertial(k: int, cfg: RobotTickConfig, est: Estimators, a_f: NDArray[np.float64],
              f_filt: NDArray[np.float64], out: NDArray[np.float64]) -> None:
    """The inertial estimator, F = m (a - g) (+ b): predict, step, the mass, bias and flags."""
    if cfg.inert_method == INERT_THESIS:
        for i in range(3):
            out[RobotOut.F_WRIST_HAT + i] = est.inert_m[i] * (a_f[i] - est.g_W[i])
        if k >= cfg.inert_start:
            thesis_inertial_step(est.inert_m, est.inert_P, est.inert_counts, a_f, f_filt,
                                 est.g_W, cfg.inert_lam)
        for i in range(3):
            out[RobotOut.M + i] = est.inert_m[i]
            out[RobotOut.BIAS + i] = 0.0
        out[RobotOut.STD_M] = np.nan
        out[RobotOut.INERT_FLAGS] = -1
        return
    st = est.inert_st
    mass_bias_predict(st, a_f, est.g_W, out[RobotOut.F_WRIST_HAT:RobotOut.F_WRIST_HAT + 3])
    used = (mass_bias_step(st, cfg.inert_cfg, a_f, f_filt, est.g_W, cfg.accel_gate)
            if k >= cfg.inert_start else 0)
    for i in range(3):
        est.inert_counts[i, 0 if i < used else 1] += 1
        out[RobotOut.M + i] = st.theta_s[0] * st.s[0]
        out[RobotOut.BIAS + i] = st.theta_s[1 + i] * st.s[1 + i] if st.s.shape[0] == 4 \
            else 0.0
    std_m = ir_std(st, 0)
    out[RobotOut.STD_M] = std_m
    out[RobotOut.INERT_FLAGS] = mass_settled_flags(est.mass_watch, cfg.inert_cfg.lam,
                                                   out[RobotOut.M], std_m, ir_flag_mask(st),
                                                   int(st.counts[3]))


@njit(cache=True)
def robot_side_tick(
    k: int,
    y_meas: NDArray[np.float64],
    cfg: RobotTickConfig,
    gate: InputGate,
    filters: Filters,
    est: Estimators,
    out: NDArray[np.float64],
) -> None:
    """Gate and filter this tick's measurements and fold them into both estimators."""
    w = filters.work
    clean = w[_W_CLEAN:_W_CLEAN + N_SENSOR]
    have_all = gate_step(gate, y_meas, clean)
    first = False
    if gate.started[0] == 0:
        if not have_all:
            for i in range(out.shape[0]):
                out[i] = np.nan
            return
        gate.started[0] = 1
        first = True
    _filter_step(filters, cfg, clean, first)
    y_filt = w[_W_FILT:_W_FILT + N_SENSOR]
    d_filt = w[_W_DFILT:_W_DFILT + 4]
    f_filt = w[_W_FFILT:_W_FFILT + 3]
    w_used, F1, w0, x_pen, xdot_pen = _penetration(cfg, est, y_filt,
                                                   w[_W_FFILT:_W_FFILT + 5], d_filt)
    fm = cfg.flex_method
    out[RobotOut.K_R] = np.nan
    out[RobotOut.TAU_R] = np.nan
    out[RobotOut.STD_K_R] = np.nan
    out[RobotOut.STD_TAU_R] = np.nan
    for i in range(3):
        out[RobotOut.EVIDENCE + i] = np.nan
    out[RobotOut.MODEL] = flexible_contact_model(fm)
    if fm == FLEX_THESIS:
        K, B, n = _thesis_flexible(cfg, est, x_pen, xdot_pen, F1, out)
    elif fm == FLEX_RELAXING:
        K, B, n = _relaxing_flexible(cfg, est, est.flex_counts, x_pen, xdot_pen, F1, out)
    elif fm == FLEX_SELECT:
        K, B, n = _select_flexible(cfg, est, x_pen, xdot_pen, F1, w0, out)
    else:
        K, B, n = _robust_flexible(cfg, fm, est.flex_st1, est.flex_st2, est.width_watch,
                                   est.flex_counts, x_pen, xdot_pen, F1, w0, out)
    _inertial(k, cfg, est, d_filt[0:3], f_filt, out)
    out[RobotOut.W0] = w0

    out[RobotOut.F1_FILT] = F1
    out[RobotOut.W_FILT] = w_used
    out[RobotOut.X_PEN] = x_pen
    out[RobotOut.XDOT_PEN] = xdot_pen
    out[RobotOut.K] = K
    out[RobotOut.B] = B
    out[RobotOut.N_EXP] = n
    for i in range(3):
        out[RobotOut.A_FILT + i] = d_filt[i]
        out[RobotOut.F_WRIST_FILT + i] = f_filt[i]
