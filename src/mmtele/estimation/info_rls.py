"""Recursive least squares in information form, with stabilised forgetting, identifiability,
hold, dead zone, scaling and projection: the robust core the improved estimators share.

State: the scaled estimate ``theta_s = theta / s`` (shape (p,)) and its information matrix
``R`` (shape (p, p)) in the RLS normalisation, ``R = sigma^2 I_F`` with ``I_F`` the Fisher
information: ``R^-1`` is the RLS ``P``, and ``sigma^2 R^-1`` the covariance of the estimate. The
prior is ``R0 = sigma^2 / P0`` for a prior variance ``P0`` of each scaled parameter.

Per tick, with scaled regressors ``phi_s = phi * s`` of the tick's measurements
``y = phi^T theta + e``::

    R     <- lam R + (1 - lam) R0,   b <- lam b + (1 - lam) R0 theta    stabilised forgetting
    R     <- R + sum_j phi_s,j phi_s,j^T,  b <- b + sum_j phi_s,j y_j  this tick's samples
    theta <- theta + R^-1 (b - R theta)       restricted to the determined directions of R

``R theta = b`` are the normal equations of the exponentially weighted least-squares problem, so
without forgetting and with every direction determined this is exactly RLS from ``theta0`` with
``P0 = R0^-1``, that is batch least squares with that prior; a correction held back (an
undetermined direction, a capped step) stays in ``b - R theta`` and is applied when it can be.

For a nonlinear model (``gradient`` mode) the step is the recursive Gauss-Newton one,
``theta <- theta + R^-1 sum_j phi_j e_j`` with ``phi`` the Jacobian and ``e`` the error at the
current estimate (Ljung & Soderstrom 1983): past samples enter only through ``R``, because their
linearisations are stale once the estimate moves. Each step is capped at ``step_max`` per scaled
parameter, a trust region for the first samples after a poor initial guess.

Why this form:

- **Numerical health.** ``R`` is a sum of positive definite and positive semi-definite terms, each
  added symmetrically, so it stays symmetric and positive definite by construction after any number
  of updates; the step solves ``R d = g`` through ``R``'s eigendecomposition (cyclic Jacobi
  rotations, :func:`ir_eigen`), which also gives the determined directions. The covariance-form
  update ``P - L phi^T P`` subtracts and can lose definiteness in floating point (the reason for
  Joseph or UD/Bierman forms there); this form never subtracts.
- **No wind-up.** Stabilised forgetting (Kulhavy & Zarrop 1993; Milek & Kraus 1995) forgets toward
  the prior information ``R0`` instead of toward zero, so ``R >= min(1, ...) R0 > 0`` always: under
  poor excitation ``P = R^-1`` is bounded by ``R0^-1`` instead of growing as ``lam^-k``. The
  forgotten information is centred at the current estimate, so an unexcited parameter holds.
- **Identifiability, live.** ``sigma^2 R^-1`` is the covariance of the estimate given the recent
  window (time constant ``1 / (1 - lam)`` samples) and the measurement noise variance
  ``sigma^2``: the Cramer-Rao bound of that window's data. A parameter whose marginal relative
  standard deviation ``sqrt(C_ii) / max(|theta_i|, s_i)`` exceeds ``tol`` is flagged not
  identifiable. The step moves the estimate only along the eigen-directions of ``R`` that are
  determined to ``tol_step`` in scaled units (``d = sum_i v_i v_i^T g / w_i`` over them) and
  holds it along the others. The two tolerances differ on purpose: a parameter is reported
  trustworthy at 5 % (``tol``), but a direction known to half a natural unit (``tol_step``)
  already carries a correction worth applying. A held grip thus still fits the force (the
  direction ``ln K + n ln x`` is well
  determined) while ``K`` and ``n`` are flagged and do not slide along the ridge.
- **Dead zone.** A sample whose a-priori error is below ``dead_zone * sigma`` adds its information
  but no correction (Egardt 1979; Peterson & Narendra 1982), so noise alone does not move a
  converged estimate. (Leaving such samples out altogether would keep only the large errors and
  make the estimate noisier, not stiller.)
- **Noise from the data.** The declared noise ``sigma`` is a prior, not a truth: the variance
  every use of ``sigma^2`` reads (the covariance, the held directions, the dead zone, the change
  detector) is the residual's, estimated online (:func:`ir_sigma2`) as the posterior mean of a
  variance under a conjugate prior worth ``NOISE_PRIOR`` samples at ``sigma^2``, over the last
  ``NOISE_SAMPLES``, each sample's squared error winsorised at ``NOISE_CLIP`` of the current
  deviations so that an object change or a start far from the truth moves it at a bounded rate
  (about 4 % a sample at the start, 0.2 % once the window is full) while the change detector
  reads it. Against a model that is not the object (a MuJoCo flexcomp departs from
  Hunt-Crossley by some 0.1-0.6 N RMS, against a pad sensor's 0.01 N) the residual's variance is
  the noise the window's Cramer-Rao bound must assume; on mmtele's own simulator, whose contact
  is the model, it is the sensor's and nothing moves.
- **Change detection.** A 100-sample average of ``(e / sigma)^2`` above ``reset_threshold``
  means the errors are no longer noise: the object changed. The information is reset to the
  prior (covariance resetting; Astrom & Wittenmark 1995, sec. 11.5), and the estimate
  re-converges at the rate of fresh data instead of the forgetting's time constant.
  The detector is **armed** only once the estimate has fitted the data: after
  ``ARM_SAMPLES`` samples in a row each below ``ARM_FRACTION`` of the threshold. It starts
  disarmed, so that the large errors of an estimate still converging from its initial guess are
  not read as a change: without the rule, a firm grip's first errors on a MuJoCo block fired the
  detector every few ticks, and each reset sent the estimate back to where it started (1472
  resets in 6 s). After a reset it re-arms once the estimate has fitted again, or after
  ``REARM_SAMPLES`` if it has not: after a real change the estimate is far off, and resetting
  again while the errors stay large lets it follow the new object at the rate of fresh data
  (re-arming only on a fit made the study's stiffness step take 3.0 s to re-converge instead of
  under 2 s), while a reset every few samples of a large transient would never let the
  information build up (an estimated width then ended 6 mm off). **Never into a storm:** a
  third reset within ``STORM_SAMPLES`` (10 s) disarms the detector instead, counted as a storm
  (``IRState.alarm[ALARM_STORMS]``), until the estimate has fitted again: resets that follow
  each other that fast are the model's misfit, not the object's changes, and each one would
  throw the window's information away (a double-stage estimator on a MuJoCo block reset every
  0.5 s, its re-arming time, at the squeeze's start).
- **Projection.** The estimate stays in the physical box ``[lo, hi]``: a parameter that a step
  would push through its bound is fixed there and the step is solved again for the others, the
  first pass of an active-set method. (Clipping alone would throw the fit away: under a held
  grip from the thesis's guess, the step is mostly along ``n``, which hits ``n = 1`` first.) A
  parameter at a bound is never flagged identifiable: the bound, not the data, decided it.

The inner loops are hand-written for p <= 6 because numpy's per-call overhead (about 1 us per
operation) would cost more than the arithmetic; the compiled update takes about 0.1 us.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit
from numpy.typing import NDArray

FLAG_IDENTIFIABLE = 1
MAX_P = 6
MODE_LINEAR = 0  # b holds the normal equations' right-hand side
MODE_GRADIENT = 1  # b holds this tick's Gauss-Newton gradient


@njit(cache=True)
def ir_forget(R: NDArray[np.float64], b: NDArray[np.float64], R0: NDArray[np.float64],
              theta_s: NDArray[np.float64], lam: float, r0_scale: float = 1.0) -> None:
    """Stabilised forgetting, once per tick: ``R <- lam R + (1 - lam) c R0`` and
    ``b <- lam b + (1 - lam) c R0 theta`` (the forgotten information centred on the estimate),
    with ``c = r0_scale`` the prior's information scaled to the noise in use (the prior variance
    ``P0`` stays ``sigma^2 / R0`` at any ``sigma``)."""
    p = R.shape[0]
    for i in range(p):
        acc = 0.0
        for j in range(p):
            R[i, j] = lam * R[i, j] + (1.0 - lam) * r0_scale * R0[i, j]
            acc += r0_scale * R0[i, j] * theta_s[j]
        b[i] = lam * b[i] + (1.0 - lam) * acc


@njit(cache=True)
def ir_accumulate(
    R: NDArray[np.float64], b: NDArray[np.float64], phi_s: NDArray[np.float64], y: float,
) -> None:
    """Add one sample ``(phi_s, y)`` (scaled regressor) to the normal equations ``R theta = b``,
    keeping ``R`` exactly symmetric."""
    p = R.shape[0]
    for i in range(p):
        b[i] += phi_s[i] * y
        for j in range(i, p):
            v = R[i, j] + phi_s[i] * phi_s[j]
            R[i, j] = v
            R[j, i] = v


@njit(cache=True)
def ir_eigen(R: NDArray[np.float64], w: NDArray[np.float64], V: NDArray[np.float64]) -> None:
    """Eigenvalues ``w`` and eigenvectors, the columns of ``V``, of the symmetric ``R`` (p, p)
    by cyclic Jacobi rotations (Golub & Van Loan 2013, sec. 8.5): accurate to rounding for the
    p <= 6 matrices here, with no allocation beyond one work matrix."""
    p = R.shape[0]
    A = np.empty((MAX_P, MAX_P))
    for i in range(p):
        for j in range(p):
            A[i, j] = R[i, j]
            V[i, j] = 1.0 if i == j else 0.0
    for _sweep in range(50):
        off = 0.0
        diag = 0.0
        for i in range(p):
            diag += A[i, i] * A[i, i]
            for j in range(i + 1, p):
                off += A[i, j] * A[i, j]
        if off <= 1e-30 * diag:
            break
        for i in range(p):
            for j in range(i + 1, p):
                if A[i, j] == 0.0:
                    continue
                tau = (A[j, j] - A[i, i]) / (2.0 * A[i, j])
                t = (1.0 if tau >= 0.0 else -1.0) / (abs(tau) + math.sqrt(1.0 + tau * tau))
                c = 1.0 / math.sqrt(1.0 + t * t)
                sn = t * c
                for k in range(p):  # A <- A J
                    aki = A[k, i]
                    akj = A[k, j]
                    A[k, i] = c * aki - sn * akj
                    A[k, j] = sn * aki + c * akj
                for k in range(p):  # A <- J^T A
                    aik = A[i, k]
                    ajk = A[j, k]
                    A[i, k] = c * aik - sn * ajk
                    A[j, k] = sn * aik + c * ajk
                for k in range(p):  # V <- V J
                    vki = V[k, i]
                    vkj = V[k, j]
                    V[k, i] = c * vki - sn * vkj
                    V[k, j] = sn * vki + c * vkj
    for i in range(p):
        w[i] = A[i, i]


@njit(cache=True)
def _subspace_step(g: NDArray[np.float64], w: NDArray[np.float64], V: NDArray[np.float64],
                   p: int, sigma2: float, ts: float, d: NDArray[np.float64]) -> None:
    """``d += sum_i v_i v_i^T g / w_i`` over the eigenpairs ``(w_i, v_i)`` (the columns of
    ``V``) of the first ``p`` whose direction is known to ``ts``: ``sigma^2 / w_i <= ts^2``."""
    w_max = 0.0
    for i in range(p):
        w_max = max(w_max, w[i])
    for i in range(p):
        if sigma2 / w[i] > ts * ts or w[i] <= 1e-12 * w_max:
            continue  # too little information along v_i (or only rounding): hold
        proj = 0.0
        for k in range(p):
            proj += V[k, i] * g[k]
        proj /= w[i]
        for k in range(p):
            d[k] += V[k, i] * proj


@njit(cache=True, inline="always")
def _marginals(V: NDArray[np.float64], w: NDArray[np.float64], p: int, sigma2: float, tol: float,
               theta_s: NDArray[np.float64], var_s: NDArray[np.float64],
               flags: NDArray[np.int64]) -> None:
    """The scaled marginal variances ``sigma^2 (R^-1)_jj`` from ``R = V diag(w) V^T``, and each
    parameter's identifiability flag."""
    for j in range(p):
        acc = 0.0
        for i in range(p):
            acc += V[j, i] * V[j, i] / w[i]
        var_s[j] = sigma2 * acc  # C = sigma^2 V diag(1/w) V^T
        ref = max(abs(theta_s[j]), 1.0)  # scaled: s_j is the parameter's natural size
        flags[j] = FLAG_IDENTIFIABLE if math.sqrt(var_s[j]) <= tol * ref else 0


@njit(cache=True, inline="always")
def _active_set(theta_s: NDArray[np.float64], R: NDArray[np.float64], g: NDArray[np.float64],
                lo_s: NDArray[np.float64], hi_s: NDArray[np.float64], p: int, sigma2: float,
                ts: float, d: NDArray[np.float64]) -> None:
    """A parameter that the step ``d`` pushes through a bound is fixed there, and the step is
    solved again for the others (one pass), so that the fit is not lost to the clamp."""
    free = np.ones(MAX_P, dtype=np.bool_)
    clamped = False
    for k in range(p):
        v = theta_s[k] + d[k]
        if v < lo_s[k] or v > hi_s[k]:
            free[k] = False
            clamped = True
    if not clamped:
        return
    gc = np.empty(MAX_P)
    for i in range(p):
        gc[i] = g[i]
    for k in range(p):
        if not free[k]:
            dk = min(max(theta_s[k] + d[k], lo_s[k]), hi_s[k]) - theta_s[k]
            d[k] = dk
            for i in range(p):
                gc[i] -= R[i, k] * dk  # move the clamped part to the right-hand side
    m = 0
    idx = np.empty(MAX_P, dtype=np.int64)
    for k in range(p):
        if free[k]:
            idx[m] = k
            m += 1
    if m > 0:
        Rs = np.empty((m, m))
        gs = np.empty(MAX_P)
        for a in range(m):
            gs[a] = gc[idx[a]]
            for c in range(m):
                Rs[a, c] = R[idx[a], idx[c]]
        ws = np.empty(MAX_P)
        Vs = np.empty((MAX_P, MAX_P))
        ir_eigen(Rs, ws, Vs)
        ds = np.zeros(MAX_P)
        _subspace_step(gs, ws, Vs, m, sigma2, ts, ds)
        for a in range(m):
            d[idx[a]] = ds[a]


@njit(cache=True)
def ir_step(
    theta_s: NDArray[np.float64],
    R: NDArray[np.float64],
    b: NDArray[np.float64],
    sigma2: float,
    tol: float,
    lo_s: NDArray[np.float64],
    hi_s: NDArray[np.float64],
    flags: NDArray[np.int64],
    var_s: NDArray[np.float64],
    normal_equations: bool = True,
    step_max: float = math.inf,
    tol_step: float = -1.0,
) -> bool:
    """Flag identifiability from ``sigma^2 R^-1``, step along the determined eigen-directions of
    ``R`` (toward the solution of ``R theta = b``, or by ``R^-1 b`` with ``b`` a gradient when
    ``normal_equations`` is False), cap the step at ``step_max``, and project onto
    ``[lo_s, hi_s]``. A direction is determined when its standard deviation, in scaled units, is
    at most ``tol_step`` (``tol`` if negative).

    ``var_s`` receives the scaled marginal variances ``sigma^2 (R^-1)_ii``. Eigenvalues below
    ``1e-12`` of the largest are rounding, not information: their directions are held. Returns
    False (and leaves ``theta_s`` unchanged) if ``R`` has no positive eigenvalue.
    """
    p = theta_s.shape[0]
    w = np.empty(MAX_P)
    V = np.empty((MAX_P, MAX_P))
    g = np.empty(MAX_P)
    ir_eigen(R, w, V)
    w_max = 0.0
    for i in range(p):
        w_max = max(w_max, w[i])
    if not w_max > 0.0:
        return False
    floor = 1e-12 * w_max  # below this an eigenvalue is rounding, not information
    for i in range(p):
        if not w[i] > floor:
            w[i] = floor
    for i in range(p):
        acc = b[i]
        if normal_equations:
            for j in range(p):
                acc -= R[i, j] * theta_s[j]
        g[i] = acc  # g = b - R theta: every correction not yet applied (or the gradient)
    _marginals(V, w, p, sigma2, tol, theta_s, var_s, flags)
    ts = tol if tol_step < 0.0 else tol_step
    d = np.zeros(MAX_P)
    _subspace_step(g, w, V, p, sigma2, ts, d)
    _active_set(theta_s, R, g, lo_s, hi_s, p, sigma2, ts, d)
    big = 0.0
    for k in range(p):
        big = max(big, abs(d[k]))
    shrink = step_max / big if big > step_max else 1.0  # trust region
    for k in range(p):
        theta_s[k] = min(max(theta_s[k] + shrink * d[k], lo_s[k]), hi_s[k])  # projection
        if theta_s[k] <= lo_s[k] or theta_s[k] >= hi_s[k]:
            flags[k] = 0  # at its bound: the bound, not the data, holds it there
    return True

class IRState(NamedTuple):
    """State of one information-form regression, for the compiled estimators."""

    theta_s: NDArray[np.float64]  # (p,) scaled estimate, theta / s
    R: NDArray[np.float64]  # (p, p) information, RLS normalisation
    R0: NDArray[np.float64]  # (p, p) prior information
    b: NDArray[np.float64]  # (p,) right-hand side of the normal equations R theta = b
    s: NDArray[np.float64]  # (p,) scale: each parameter's natural size
    lo_s: NDArray[np.float64]  # (p,) scaled lower bounds
    hi_s: NDArray[np.float64]  # (p,) scaled upper bounds
    flags: NDArray[np.int64]  # (p,) FLAG_IDENTIFIABLE or 0
    var_s: NDArray[np.float64]  # (p,) scaled marginal variances
    phi_s: NDArray[np.float64]  # (p,) scratch
    counts: NDArray[np.int64]  # [samples used, samples skipped, tick open, resets]
    alarm: NDArray[np.float64]  # (N_ALARM,) ALARM_*: the detector's and the noise's state
    mode: NDArray[np.int64]  # (1,) MODE_LINEAR or MODE_GRADIENT


(ALARM_MEAN, ALARM_ARMED, ALARM_SINCE, ALARM_E2, ALARM_W, ALARM_PREV, ALARM_STORMS,
 ALARM_FIT) = range(8)
N_ALARM = 8
"""In ``IRState.alarm``: the short average of ``(e / sigma)^2``; the detector's state (0.0 not
yet armed, 1.0 armed, 2.0 re-converging after a reset, 3.0 disarmed by a storm); the samples
since the start or the last reset; the noise's weighted sum of squared errors and its weight
(:func:`ir_sigma2`); the samples since the reset before the last (the storm rule); the
storms; the samples in a row whose ``(e / sigma)^2`` was below ``ARM_FRACTION`` of the
threshold (the arming rule)."""
NOISE_PRIOR = 200.0
"""The declared noise's weight in the noise estimate [samples]: 0.2 s at 1 kHz."""
NOISE_SAMPLES = 5000.0
"""The noise estimate's memory [samples]: the default flexible forgetting's window, 5 s."""
NOISE_CLIP = 3.0
"""Each squared error enters the noise estimate at most ``NOISE_CLIP^2`` times the current
variance; :data:`NOISE_CONSISTENCY` makes the winsorised mean unbiased for Gaussian errors."""
NOISE_CONSISTENCY = 0.9707
"""``E[min(z^2, 9)]`` for a standard normal ``z``."""
STORM_SAMPLES = 10000.0
"""The storm rule's memory [samples]: 10 s at 1 kHz. A third reset within it is a storm."""
ARM_SAMPLES = 100
"""Samples after the start before the change detector may arm, and between two resets (the
average's length)."""
REARM_SAMPLES = 500
"""After a reset the detector re-arms once the estimate has fitted again, or after this many
samples if it has not (0.5 s at 1 kHz)."""
ARM_FRACTION = 0.1
"""The detector arms once ``ARM_SAMPLES`` samples in a row have had ``(e / sigma)^2`` below this
fraction of ``reset_threshold`` (at the default 100: errors within about 3 sigma): the estimate
has fitted the data. (An average would carry the first errors from the initial guess, some
1e4 times the threshold, for most of a second.)"""


HOLD_DECLARED, HOLD_DATA, HOLD_DATA_ARMED = 0, 1, 2
"""The noise at which ``ir_step`` judges a direction determined (``IRConfig.hold``): the
declared one, the data's (:func:`ir_sigma2`), or the data's once the change detector has armed
(the estimate has fitted the data) and the declared before. The last is for an estimator whose
information at its initial guess is small (Gauss-Newton in ``ln K``, whose Jacobian is the
predicted force): held at the data's noise from the start, the guess's misfit, read as noise,
held it at its guess; held at the declared noise after it has fitted, a MuJoCo block's
unmodelled force under a held grip slid ``K`` and ``n`` along their ridge to ``n``'s bound."""


class IRConfig(NamedTuple):
    lam: float  # forgetting factor in (0, 1]
    sigma2: float  # measurement noise variance [unit of y ^2]
    tol: float  # relative standard deviation below which a parameter is identifiable
    dead_zone: float  # errors below dead_zone * sigma correct nothing (0: off)
    step_max: float = math.inf  # largest step per tick of any scaled parameter
    tol_step: float = 0.5  # directions known worse than this (scaled std) are held
    reset_threshold: float = math.inf  # mean normalised squared error that signals a change
    hold: int = 0  # the noise directions are held at: HOLD_DECLARED, HOLD_DATA, HOLD_DATA_ARMED


def ir_state(
    theta0: NDArray[np.float64] | list[float],
    scale: NDArray[np.float64] | list[float],
    P0: float | NDArray[np.float64],
    sigma: float,
    lo: NDArray[np.float64] | list[float],
    hi: NDArray[np.float64] | list[float],
    mode: int = MODE_LINEAR,
) -> IRState:
    """A fresh state at ``theta0`` with prior variance ``P0`` of each scaled parameter."""
    theta0 = np.asarray(theta0, dtype=float)
    s = np.asarray(scale, dtype=float)
    p = theta0.size
    R0 = np.diag(np.broadcast_to(sigma * sigma / np.asarray(P0, dtype=float), (p,)).copy())
    b = R0 @ (theta0 / s) if mode == MODE_LINEAR else np.zeros(p)
    return IRState(theta_s=theta0 / s, R=R0.copy(), R0=R0, b=b, s=s,
                   lo_s=np.asarray(lo, float) / s, hi_s=np.asarray(hi, float) / s,
                   flags=np.zeros(p, np.int64), var_s=np.full(p, np.inf), phi_s=np.zeros(p),
                   counts=np.zeros(4, np.int64), mode=np.array([mode], np.int64),
                   alarm=_alarm0())


def _alarm0() -> NDArray[np.float64]:
    al = np.zeros(N_ALARM)
    al[ALARM_PREV] = np.inf  # no reset yet
    return al


@njit(cache=True)
def ir_reset(st: IRState) -> None:
    """Forget everything but the prior, centred on the current estimate (covariance resetting),
    and count it."""
    p = st.theta_s.shape[0]
    for i in range(p):
        acc = 0.0
        for j in range(p):
            st.R[i, j] = st.R0[i, j]
            acc += st.R0[i, j] * st.theta_s[j]
        st.b[i] = acc if st.mode[0] == MODE_LINEAR else 0.0
    st.alarm[ALARM_PREV] = st.alarm[ALARM_SINCE] if st.counts[3] > 0 else math.inf
    st.alarm[ALARM_MEAN] = 0.0
    st.alarm[ALARM_SINCE] = 0.0
    st.alarm[ALARM_FIT] = 0.0
    st.alarm[ALARM_ARMED] = 2.0  # re-converging: armed again once fitted, or after REARM_SAMPLES
    st.counts[3] += 1


@njit(cache=True)
def ir_sigma2(st: IRState, cfg: IRConfig) -> float:
    """The residual's variance [unit of y ^2] estimated from the data: the declared
    ``cfg.sigma2`` worth :data:`NOISE_PRIOR` samples, and the window's winsorised squared
    errors."""
    al = st.alarm
    return (NOISE_PRIOR * cfg.sigma2 + al[ALARM_E2]) / (NOISE_PRIOR + al[ALARM_W])


@njit(cache=True)
def ir_hold_sigma2(st: IRState, cfg: IRConfig, s2: float) -> float:
    """The noise variance at which directions are judged determined (:data:`HOLD_DATA_ARMED`),
    given the data's ``s2``."""
    if cfg.hold == HOLD_DATA or (cfg.hold == HOLD_DATA_ARMED and st.alarm[ALARM_ARMED] == 1.0):
        return s2
    return cfg.sigma2


@njit(cache=True)
def _noise_add(st: IRState, s2: float, e: float) -> None:
    """Fold one a-priori error ``e`` into the noise estimate, given its current ``s2``."""
    al = st.alarm
    ln = 1.0 - 1.0 / NOISE_SAMPLES
    al[ALARM_E2] = ln * al[ALARM_E2] + min(e * e, NOISE_CLIP * NOISE_CLIP * s2) / NOISE_CONSISTENCY
    al[ALARM_W] = ln * al[ALARM_W] + 1.0


@njit(cache=True)
def ir_begin(st: IRState, cfg: IRConfig) -> None:
    """Start a tick. Forgetting waits for the tick's first sample, so a tick whose samples were
    all rejected as invalid changes nothing at all."""
    st.counts[2] = 0


@njit(cache=True)
def ir_add(st: IRState, cfg: IRConfig, e: float) -> None:
    """Add one sample whose scaled regressor is in ``st.phi_s`` and whose a-priori error at the
    current estimate is ``e`` (its pseudo-measurement is ``e + phi_s^T theta_s``)."""
    # change detection: a short average of (e / sigma)^2 far above 1 means the object changed,
    # not the noise; the information is then reset to the prior so the estimate re-converges.
    # sigma^2 is the residual's, from the data (ir_sigma2), read before this sample enters it
    s2 = ir_sigma2(st, cfg)
    _noise_add(st, s2, e)
    z = e * e / s2
    al = st.alarm
    al[ALARM_MEAN] = 0.99 * al[ALARM_MEAN] + 0.01 * min(z, 1e6)
    al[ALARM_SINCE] += 1.0
    al[ALARM_PREV] += 1.0
    al[ALARM_FIT] = al[ALARM_FIT] + 1.0 if z < ARM_FRACTION * cfg.reset_threshold else 0.0
    if al[ALARM_ARMED] != 1.0 and al[ALARM_FIT] >= ARM_SAMPLES:
        al[ALARM_ARMED] = 1.0  # the estimate has fitted the data: a change can now be seen
        al[ALARM_MEAN] = min(al[ALARM_MEAN], 1.0)  # the fit's, not the start's
    elif al[ALARM_ARMED] == 2.0 and al[ALARM_SINCE] >= REARM_SAMPLES:
        al[ALARM_ARMED] = 1.0  # a reset's re-convergence has had its time
    if al[ALARM_ARMED] == 1.0 and al[ALARM_MEAN] > cfg.reset_threshold:
        if al[ALARM_PREV] < STORM_SAMPLES:  # a third reset within 10 s of the one before last:
            al[ALARM_ARMED] = 3.0  # the model's misfit; disarmed until the estimate fits again
            al[ALARM_STORMS] += 1.0
        else:
            ir_reset(st)
    if abs(e) < cfg.dead_zone * math.sqrt(s2):
        e = 0.0  # dead zone: the sample's information counts, its correction does not
    if st.counts[2] == 0:
        ir_forget(st.R, st.b, st.R0, st.theta_s, cfg.lam, ir_hold_sigma2(st, cfg, s2) / cfg.sigma2)
        if st.mode[0] == MODE_GRADIENT:
            st.b[:] = 0.0  # the gradient starts afresh each tick
        st.counts[2] = 1
    y = e
    if st.mode[0] == MODE_LINEAR:
        for i in range(st.theta_s.shape[0]):
            y += st.phi_s[i] * st.theta_s[i]  # pseudo-measurement: the sample itself
    ir_accumulate(st.R, st.b, st.phi_s, y)  # gradient mode: b += phi e
    st.counts[0] += 1


@njit(cache=True)
def ir_end(st: IRState, cfg: IRConfig) -> None:
    """End a tick: flag, step, project (nothing if no sample was added)."""
    if st.counts[2] == 0:
        return
    s2 = ir_sigma2(st, cfg)
    s2_hold = ir_hold_sigma2(st, cfg, s2)
    before = st.theta_s.copy()
    if not ir_step(st.theta_s, st.R, st.b, s2_hold, cfg.tol, st.lo_s, st.hi_s, st.flags,
                   st.var_s, st.mode[0] == MODE_LINEAR, cfg.step_max, cfg.tol_step):
        return
    # the covariance at the data's noise, whatever noise held the directions; flags from it
    for j in range(st.theta_s.shape[0]):
        st.var_s[j] *= s2 / s2_hold
        ref = max(abs(before[j]), 1.0)
        at_bound = st.theta_s[j] <= st.lo_s[j] or st.theta_s[j] >= st.hi_s[j]
        st.flags[j] = FLAG_IDENTIFIABLE if math.sqrt(st.var_s[j]) <= cfg.tol * ref and \
            not at_bound else 0


@njit(cache=True)
def ir_std(st: IRState, i: int) -> float:
    """Standard deviation of parameter ``i`` in its own units."""
    return math.sqrt(st.var_s[i]) * st.s[i]


@njit(cache=True)
def ir_flag_mask(st: IRState) -> int:
    """Bit ``i`` set where parameter ``i`` is identifiable."""
    mask = 0
    for i in range(st.flags.shape[0]):
        if st.flags[i] == FLAG_IDENTIFIABLE:
            mask |= 1 << i
    return mask


