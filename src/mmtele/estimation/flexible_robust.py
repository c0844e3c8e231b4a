"""Flexible (contact) estimators beyond the thesis's log trick, on the information-form core.

Each is a compiled step function ``*_step(states, cfg, x, xdot, F) -> used`` over penetration
``x`` [m] (from the grip width and the object's width), its rate ``xdot`` [m/s] and the finger
force ``F`` [N], plus a prediction ``*_predict`` and the physical parameters ``*_physical``. A
sample that is not finite, or has ``x <= 0`` (no contact), is skipped and counted, and the state is
left unchanged.

**Gauss-Newton** (``FLEX_GAUSS_NEWTON``), recommended. The recursive Gauss-Newton
(recursive prediction-error) method of Ljung & Soderstrom (1983) on the Hunt-Crossley model itself,
``F = K x^n + B x^n xdot = exp(theta_0) x^theta_2 (1 + theta_1 xdot)``, with
``theta = [ln K, B/K, n]`` and optionally the object's width ``w0`` (``x = (w0 - w) / 2``). Each
tick linearises at the current estimate, ``J = dF/dtheta = F [1, xdot / (1 + theta_1 xdot),
ln x (, n / 2x)]``, and folds ``(J, F_meas - F_hat)`` into the core. The force is fitted, not its
log, so additive force noise stays additive and Gaussian: there is no transform bias, and the
core's ``sigma^2 R^-1`` is the Cramer-Rao covariance of the window. The log-parametrisation of
``K`` is what makes Gauss-Newton converge from a guess four decades off (the thesis's ``K = 50``):
in ``[K, B, n]`` the model is linear in ``K`` but its curvature along the ``K``-``n`` ridge
defeats the linearisation, while in ``ln K`` the Jacobian is the log-linear regressor weighted by
``F``, nearly constant along the ridge; the core's trust region caps the first steps. Chosen over
an EKF/UKF because the parameters are constant (an EKF with random-walk parameters and process
noise ``Q`` reduces to this estimator with forgetting, with ``Q`` as one more thing to tune), and
because the model is linear in ``K`` and ``B`` so the only nonlinearity, ``n``, is mild:
Gauss-Newton steps converge in a few samples once ``x`` is excited. The eigen-direction hold of
the core keeps ``K`` and ``n`` from sliding along ``ln K + n ln x = ln F`` under a held grip, and
flags them.

**Double stage** (``FLEX_DOUBLE_STAGE``), after Diolaiti, Melchiorri & Stramigioli (2005). Stage 1
estimates ``[K, B]`` by linear least squares on ``F = K x^n_hat + B x^n_hat xdot`` at the current
``n_hat``, which fixes the damping ratio ``B/K``; stage 2 estimates ``[ln K, n]`` by linear least
squares on ``ln F - ln(1 + (B/K)_hat xdot) = ln K + n ln x``, the log-linear regression with the
damping removed exactly instead of by the thesis's ``ln(1 + u) ~ u``. The stages are coupled
through ``n_hat`` and ``(B/K)_hat`` each tick; the reported ``K`` and ``n`` are stage 2's and
``B = (B/K)_hat K``. A first version that let stage 2 estimate ``n`` alone, with ``K`` from stage
1, converged like block coordinate descent along the ``K``-``n`` ridge: minutes instead of
seconds.

**Kelvin-Voigt** (``FLEX_KELVIN_VOIGT``): the classic linear baseline ``F = k x + b xdot``,
reported as ``K = k``, ``B = b``, ``n = 1``.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

from mmtele.estimation.info_rls import (
    MODE_GRADIENT,
    MODE_LINEAR,
    IRConfig,
    IRState,
    ir_add,
    ir_begin,
    ir_end,
    ir_flag_mask,
    ir_reset,
    ir_state,
    ir_std,
)
from mmtele.models.contact import (
    CONTACT_HUNT_CROSSLEY,
    CONTACT_KELVIN_VOIGT,
    CONTACT_RELAXING,
    contact_force,
)

FLEX_THESIS = 0
FLEX_DOUBLE_STAGE = 1
FLEX_GAUSS_NEWTON = 2
FLEX_KELVIN_VOIGT = 3
FLEX_RELAXING = 4
"""Hunt-Crossley with one relaxing branch (:mod:`mmtele.estimation.relaxing`)."""
FLEX_SELECT = 5
"""Hunt-Crossley, Kelvin-Voigt and the relaxing contact side by side, the one in use chosen by
its out-of-sample predictions (:mod:`mmtele.estimation.selection`)."""
FLEX_METHODS = {"thesis": FLEX_THESIS, "double_stage": FLEX_DOUBLE_STAGE,
                "gauss_newton": FLEX_GAUSS_NEWTON, "kelvin_voigt": FLEX_KELVIN_VOIGT,
                "relaxing": FLEX_RELAXING, "select": FLEX_SELECT}


@njit(cache=True)
def flexible_contact_model(method: int) -> int:
    """The contact model (:mod:`mmtele.models.contact`) a flexible method estimates: Kelvin-Voigt
    for ``kelvin_voigt``, the relaxing contact for ``relaxing``, Hunt-Crossley for the others."""
    if method == FLEX_KELVIN_VOIGT:
        return CONTACT_KELVIN_VOIGT
    return CONTACT_RELAXING if method == FLEX_RELAXING else CONTACT_HUNT_CROSSLEY


@njit(cache=True)
def _usable(x: float, xdot: float, F: float) -> bool:
    """A sample in the contact models' domain: finite, and in contact (``x > 0``)."""
    return math.isfinite(x) and math.isfinite(xdot) and math.isfinite(F) and x > 0.0


@njit(cache=True)
def gn_width(st: IRState, w0_fixed: float) -> float:
    """The object width [m] the estimator uses: its estimate if it has four parameters."""
    return st.theta_s[3] * st.s[3] if st.theta_s.shape[0] == 4 else w0_fixed


X_MIN = 1e-5
"""The least penetration [m] per finger the width estimate keeps while the finger force says the
fingers are in contact (:func:`gn_width_floor`)."""
CONTACT_SIGMAS = 5.0
"""A finger force above this many of the flexible noise's standard deviations means contact."""


@njit(cache=True)
def gn_width_floor(st: IRState, cfg: IRConfig, w: float, F: float) -> None:
    """Keep the estimated width ``w0`` where the contact can be seen: while the finger force
    ``F`` [N] says the fingers touch the object, ``w0`` stays at least ``2 X_MIN`` above the
    grip width ``w`` [m] (its lower bound in the projection, and the estimate raised to it if
    it is below). A width below the grip would put every sample outside the model's domain
    (no penetration), so that no sample could ever correct it: the estimate would be locked out
    of the contact for good. Out of contact the bound is 0. No-op with the width fixed."""
    if st.theta_s.shape[0] != 4:
        return
    if math.isfinite(w) and math.isfinite(F) and F > CONTACT_SIGMAS * math.sqrt(cfg.sigma2):
        floor_s = (w + 2.0 * X_MIN) / st.s[3]
        st.lo_s[3] = floor_s
        if st.theta_s[3] < floor_s:
            st.theta_s[3] = floor_s
    else:
        st.lo_s[3] = 0.0


# the width watch (Estimators.width_watch): weighted sums of the penetration and its square
# (over SPREAD_SAMPLES), of the estimates of ln K, n and w0 (over the estimator's window), of the
# normalised squared a-priori error weighted by each sample's leverage and of the leverages
# (over the estimator's window), and of the two windows' weights
WW_X, WW_X2, WW_LNK, WW_N_EXP, WW_W0, WW_Z, WW_N, WW_NX, WW_LEV, WW_SIZE = range(10)
Z_FIT = 2.0
"""With the width estimated, nothing is flagged identifiable while the window's mean of
``(e / sigma)^2`` exceeds this, ``sigma`` the declared noise: the standard deviations are the
Cramer-Rao bound of a fit whose errors are the sensor's, which a fit whose high-leverage errors
are larger than that does not have. (Judged at the noise estimated from the residual instead,
:func:`mmtele.estimation.info_rls.ir_sigma2`, the test passes by construction: on a MuJoCo
block a width 0.5 mm off was flagged for 2.5 s. On a MuJoCo
block the width and ``n`` then settled together 1.7 mm and 35 % away from the batch optimum,
with standard deviations of 10 um: a fit that was not the data's.) The mean is weighted by each
sample's leverage, ``(x - mean x)^2``, the information it carries about the curve's shape, so
that a held grip after a squeeze, which fits any point of the ridge, does not dilute how badly
the squeeze itself was fitted."""
EXCITE = 0.1
"""With the width estimated, ``K``, ``n`` and ``w0`` count as identifiable only while the
penetration's recent spread (over the last :data:`SPREAD_SAMPLES`) is at least this fraction of
its mean: a held grip determines one combination of the three, and an unmodelled force change
(the object's shift, a flexcomp's chatter) then pulls them along it while the information
still looks high. The spread is the recent one, not the estimator's whole window: with the
width free, what a squeeze told is trusted while the squeeze goes on, not for the window's
memory after it (on a MuJoCo block the three settled 1.7 mm and 35 % off while the window still
held the squeeze)."""
SPREAD_SAMPLES = 2000.0
"""The spread's memory [samples]: 2 s at 1 kHz, half a period of a 0.25 Hz squeeze."""
WATCH_FILL = 0.1
"""The width watch judges the spread (and sets any of the three bits) only once its window
holds this share of its memory (a tenth of ``1 / (1 - lam)`` samples: 0.5 s at the default
forgetting), so that the spread is the data's, not the filters' start."""
SETTLED_SIGMAS = 2.0
"""With the width estimated, ``K``, ``n`` and ``w0`` count as identifiable only once each has
settled: within this many of its standard deviations of its own average over the window. While
they are still converging (slowly, along the ridge the width opens) their error is the
convergence's, which the standard deviation (the window's Cramer-Rao bound) does not cover."""


@njit(cache=True)
def _settled(ww: NDArray[np.float64], i: int, v: float, std: float) -> bool:
    return abs(v - ww[i] / ww[WW_N]) <= SETTLED_SIGMAS * std


@njit(cache=True)
def gn_width_flags(ww: NDArray[np.float64], lam: float, x: float, z: float,
                   theta: NDArray[np.float64], std: NDArray[np.float64], flags: int) -> int:
    """The identifiability bits ``flags`` of a Gauss-Newton estimate with the width estimated,
    after the width watch ``ww`` has taken this tick's penetration ``x`` [m], its normalised
    squared a-priori error ``z`` and the estimate ``theta`` = ``[ln K, n, w0]`` with its standard
    deviations ``std`` (with the estimator's forgetting ``lam``): all cleared while the fit is
    worse than the noise (:data:`Z_FIT`); bits 0 (K), 2 (n) and 3 (w0) cleared without
    :data:`EXCITE`, and each until it has settled (:data:`SETTLED_SIGMAS`)."""
    if math.isfinite(x) and x > 0.0 and math.isfinite(theta[2]) and math.isfinite(z):
        lev = (x - ww[WW_X] / ww[WW_NX]) ** 2 if ww[WW_NX] > 0.0 else 0.0
        ww[WW_Z] = lam * ww[WW_Z] + (1.0 - lam) * lev * min(z, 1e6)
        ww[WW_LEV] = lam * ww[WW_LEV] + (1.0 - lam) * lev
        ls = 1.0 - 1.0 / SPREAD_SAMPLES  # the spread's forgetting
        ww[WW_X] = ls * ww[WW_X] + (1.0 - ls) * x
        ww[WW_X2] = ls * ww[WW_X2] + (1.0 - ls) * x * x
        ww[WW_NX] = ls * ww[WW_NX] + (1.0 - ls)
        ww[WW_LNK] = lam * ww[WW_LNK] + (1.0 - lam) * theta[0]
        ww[WW_N_EXP] = lam * ww[WW_N_EXP] + (1.0 - lam) * theta[1]
        ww[WW_W0] = lam * ww[WW_W0] + (1.0 - lam) * theta[2]
        ww[WW_N] = lam * ww[WW_N] + (1.0 - lam)
    if ww[WW_N] < WATCH_FILL:
        return flags & ~13  # too few samples yet to judge the spread
    if not (ww[WW_LEV] > 0.0 and ww[WW_Z] / ww[WW_LEV] <= Z_FIT):
        return 0  # the errors exceed the noise the standard deviations assume
    mean = ww[WW_X] / ww[WW_NX]
    spread = math.sqrt(max(ww[WW_X2] / ww[WW_NX] - mean * mean, 0.0))
    if not spread >= EXCITE * mean:
        return flags & ~13  # K, n, w0: one combination of them is known, not each
    for bit, i, j in ((0, WW_LNK, 0), (2, WW_N_EXP, 1), (3, WW_W0, 2)):
        if not _settled(ww, i, theta[j], std[j]):
            flags &= ~(1 << bit)
    return flags


@njit(cache=True)
def width_misfit(ww: NDArray[np.float64]) -> float:
    """How much the width watch's leverage-weighted squared errors exceed the declared noise's:
    ``max(1, sum(lev z) / sum(lev))`` (:data:`Z_FIT`). The width's Cramer-Rao standard deviation
    assumes errors at the declared noise; where the high-leverage samples, those that carry the
    width, are fitted this many times worse, the variance is that many times larger (the
    sandwich form of the covariance, ``(J^T J)^-1 J^T diag(e^2) J (J^T J)^-1``, along the width's
    direction). On a MuJoCo block the unscaled deviation read 0.05 mm with the width 0.46 mm
    off."""
    if not (ww[WW_LEV] > 0.0 and math.isfinite(ww[WW_Z])):
        return 1.0
    return max(1.0, ww[WW_Z] / ww[WW_LEV])


@njit(cache=True)
def gn_width_hold(st: IRState, ww: NDArray[np.float64]) -> None:
    """Hold the estimated width where it is unless the penetration is excited: while the width
    watch ``ww`` (:func:`gn_width_flags`, as of the last tick) has not yet filled
    (:data:`WATCH_FILL`) or the penetration's recent spread is below :data:`EXCITE` of its mean,
    ``w0``'s bounds in the projection close on its estimate, so that no step moves it; else its
    upper bound opens (the lower is :func:`gn_width_floor`'s). A held grip determines one
    combination of ``K``, ``n`` and ``w0``; an unmodelled force change under it (a flexcomp's
    chatter, the block's creep) otherwise slides all three along it: from the right width the
    estimate jumped to 74.8 mm within 50 ms of a MuJoCo block's contact, ``n`` at its bound. Call
    it after :func:`gn_width_floor`. No-op with the width fixed."""
    if st.theta_s.shape[0] != 4:
        return
    excited = False
    if ww[WW_N] >= WATCH_FILL and ww[WW_NX] > 0.0:
        mean = ww[WW_X] / ww[WW_NX]
        spread = math.sqrt(max(ww[WW_X2] / ww[WW_NX] - mean * mean, 0.0))
        excited = spread >= EXCITE * mean
    if excited:
        st.hi_s[3] = math.inf
    else:
        st.lo_s[3] = st.theta_s[3]
        st.hi_s[3] = st.theta_s[3]


WW_BETA = WW_W0
"""With the width known, the watch's slot for ``w0`` holds the damping ratio ``B/K`` [s/m]."""
WW_RESETS = WW_Z
"""With the width known, the watch's slot for the errors holds the resets it has seen."""
WW_OFF = WW_LEV
"""With the width known, the watch's slot for the leverages holds the ticks in a row in which the
information alone did not determine ``K``."""
OFF_SAMPLES = 500.0
"""Ticks in a row without the information's ``K`` bit after which the average starts afresh
(0.5 s at 1 kHz): a start from the initial guess, a held grip; not a flicker."""
SETTLED_FLOOR = 0.01
"""With the width known, an estimate that stays within this fraction of its own average over the
window has settled, however small its standard deviation: a parameter that moves by 1 % moves the
model's force by about as much, which the operator side's rendering does not tell from noise. On
the native squeeze, without this floor, Gauss-Newton's ``K`` and ``n`` were flagged 68 % of the
run instead of 96 %, the estimate's wander with the squeeze's phase crossing two standard
deviations, while its ``K`` ended within 0.003 % of the truth."""


@njit(cache=True)
def settled_flags(ww: NDArray[np.float64], lam: float, theta: NDArray[np.float64],
                  std: NDArray[np.float64], flags: int, resets: int = 0) -> int:
    """The identifiability bits ``flags`` of a robust estimate with the width known, after the
    watch ``ww`` has taken this tick's ``theta`` = ``[ln K, n, B/K]`` with its standard deviations
    ``std``: bits 0 (K), 1 (B) and 2 (n) each cleared until its estimate has settled within
    :data:`SETTLED_SIGMAS` standard deviations (or :data:`SETTLED_FLOOR`) of its own average over
    the estimator's window (forgetting ``lam``), and bit 1 with bit 0
    (``B = (B/K) K``). The information rule alone keeps a squeeze's bits set for as long as the
    window remembers the squeeze, which is right while the data go on agreeing with it; a
    contact that changes under a held grip (a block creeping along the pads) then pulls the
    estimate along the ridge ``ln K + n ln x`` faster than its standard deviation allows, and
    the bits say so. The average starts afresh when the estimator has reset (``resets``, its
    count, has moved): the object changed; and while the information alone has not determined
    ``K`` for :data:`OFF_SAMPLES` in a row. (It started afresh at every such tick; with the
    standard deviations at the data's noise that flickers on a model that does not fit, and an
    average half a second long let Kelvin-Voigt's ``K``, which moves with the squeeze's phase,
    be flagged 40 % of the native squeeze instead of 5 %.)"""
    ww[WW_OFF] = 0.0 if flags & 1 else ww[WW_OFF] + 1.0
    if resets != ww[WW_RESETS] or ww[WW_OFF] > OFF_SAMPLES:  # the average starts afresh
        ww[WW_LNK] = ww[WW_N_EXP] = ww[WW_BETA] = ww[WW_N] = 0.0
        ww[WW_RESETS] = resets
    if math.isfinite(theta[0]) and math.isfinite(theta[1]) and math.isfinite(theta[2]):
        ww[WW_LNK] = lam * ww[WW_LNK] + (1.0 - lam) * theta[0]
        ww[WW_N_EXP] = lam * ww[WW_N_EXP] + (1.0 - lam) * theta[1]
        ww[WW_BETA] = lam * ww[WW_BETA] + (1.0 - lam) * theta[2]
        ww[WW_N] = lam * ww[WW_N] + (1.0 - lam)
    fixed = 4 if std[1] == 0.0 else 0  # n fixed by the model (Kelvin-Voigt): nothing to settle
    if ww[WW_N] < WATCH_FILL:
        return flags & (~7 | fixed)  # too few samples yet to have an average
    for bit, i, j in ((0, WW_LNK, 0), (2, WW_N_EXP, 1), (1, WW_BETA, 2)):
        avg = ww[i] / ww[WW_N]
        # ln K: a relative tolerance already; n and B/K: relative to their average
        floor = SETTLED_FLOOR * (1.0 if j == 0 else abs(avg))
        moved = abs(theta[j] - avg)
        if std[j] != 0.0 and not moved <= max(SETTLED_SIGMAS * std[j], floor):
            flags &= ~(1 << bit)
    if not flags & 1:
        flags &= ~2  # B = (B/K) K moves with K
    return flags


@njit(cache=True)
def gn_width_std(st: IRState) -> float:
    """The estimated width's standard deviation [m] (NaN with the width fixed)."""
    return ir_std(st, 3) if st.theta_s.shape[0] == 4 else math.nan


@njit(cache=True)
def gn_model(theta_s: NDArray[np.float64], s: NDArray[np.float64], x: float, xdot: float,
             phi_s: NDArray[np.float64]) -> float:
    """The Gauss-Newton method's model and its Jacobian in scaled parameters: returns
    ``F = K x^n (1 + (B/K) xdot)`` [N] at ``theta = theta_s * s`` = ``[ln K, B/K, n(, w0)]``, and
    fills ``phi_s`` with ``dF/dtheta_s`` (the regressor the update uses). With ``w0`` estimated,
    ``x`` is the penetration at that width, ``(w0 - w) / 2``, so ``dF/dw0 = (dF/dx) / 2``."""
    lnK = theta_s[0] * s[0]
    beta = theta_s[1] * s[1]
    n = theta_s[2] * s[2]
    damp = 1.0 + beta * xdot
    f = math.exp(lnK + n * math.log(x)) * damp  # F = K x^n (1 + (B/K) xdot)
    phi_s[0] = f * s[0]  # dF/d ln K = F
    phi_s[1] = f / damp * xdot * s[1]  # dF/d(B/K) = K x^n xdot
    phi_s[2] = f * math.log(x) * s[2]  # dF/dn = F ln x
    if theta_s.shape[0] == 4:
        phi_s[3] = 0.5 * f * n / x * s[3]  # dF/dw0 = (dF/dx) / 2 at fixed xdot
    return f


@njit(cache=True)
def gauss_newton_step(st: IRState, cfg: IRConfig, x: float, xdot: float, F: float) -> bool:
    """One recursive Gauss-Newton update of ``[ln K, B/K, n(, w0)]``."""
    if not _usable(x, xdot, F):
        st.counts[1] += 1
        return False
    if not 1.0 + st.theta_s[1] * st.s[1] * xdot > 0.0:
        st.counts[1] += 1  # a release faster than the damping allows: the contact is not pushing
        return False
    ir_begin(st, cfg)
    f = gn_model(st.theta_s, st.s, x, xdot, st.phi_s)
    ir_add(st, cfg, F - f)
    ir_end(st, cfg)
    return True


@njit(cache=True)
def double_stage_step(st1: IRState, st2: IRState, cfg1: IRConfig, cfg2: IRConfig, x: float,
                      xdot: float, F: float) -> bool:
    """Stage 1 on ``[K, B]`` at the current ``n``, then stage 2 on ``[ln K, n]``."""
    if not _usable(x, xdot, F):
        st1.counts[1] += 1
        return False
    n = st2.theta_s[1] * st2.s[1]
    xn = x**n
    K = st1.theta_s[0] * st1.s[0]
    B = st1.theta_s[1] * st1.s[1]
    resets = st1.counts[3]
    ir_begin(st1, cfg1)
    st1.phi_s[0] = xn * st1.s[0]
    st1.phi_s[1] = xn * xdot * st1.s[1]
    ir_add(st1, cfg1, F - (K * xn + B * xn * xdot))  # stage 1: F = K x^n + B x^n xdot
    ir_end(st1, cfg1)
    if st1.counts[3] != resets:  # stage 1 saw the object change: stage 2 starts afresh too
        ir_reset(st2)
    ratio = st1.theta_s[1] * st1.s[1] / max(st1.theta_s[0] * st1.s[0], 1e-300)  # B/K
    damp = 1.0 + ratio * xdot
    ir_begin(st2, cfg2)
    if F > 0.0 and damp > 0.0:
        lnx = math.log(x)
        y2 = math.log(F) - math.log(damp)  # ln F - ln(1 + (B/K) xdot) = ln K + n ln x
        st2.phi_s[0] = st2.s[0]
        st2.phi_s[1] = lnx * st2.s[1]
        ir_add(st2, cfg2, y2 - (st2.theta_s[0] * st2.s[0] + n * lnx))
    else:
        st2.counts[1] += 1
    ir_end(st2, cfg2)
    return True


@njit(cache=True)
def kelvin_voigt_step(st: IRState, cfg: IRConfig, x: float, xdot: float, F: float) -> bool:
    """One update of ``[k, b]`` on ``F = k x + b xdot``."""
    if not _usable(x, xdot, F):
        st.counts[1] += 1
        return False
    k = st.theta_s[0] * st.s[0]
    b = st.theta_s[1] * st.s[1]
    ir_begin(st, cfg)
    st.phi_s[0] = x * st.s[0]
    st.phi_s[1] = xdot * st.s[1]
    ir_add(st, cfg, F - (k * x + b * xdot))
    ir_end(st, cfg)
    return True


@njit(cache=True)
def robust_flexible_physical(method: int, st1: IRState, st2: IRState) -> tuple[float, float, float]:
    """``(K, B, n)`` of a robust flexible estimator."""
    if method == FLEX_DOUBLE_STAGE:
        K = math.exp(st2.theta_s[0] * st2.s[0])
        ratio = st1.theta_s[1] * st1.s[1] / max(st1.theta_s[0] * st1.s[0], 1e-300)
        return K, ratio * K, st2.theta_s[1] * st2.s[1]
    if method == FLEX_KELVIN_VOIGT:
        return st1.theta_s[0] * st1.s[0], st1.theta_s[1] * st1.s[1], 1.0
    K = math.exp(st1.theta_s[0] * st1.s[0])
    return K, st1.theta_s[1] * st1.s[1] * K, st1.theta_s[2] * st1.s[2]


@njit(cache=True)
def robust_flexible_confidence(method: int, st1: IRState, st2: IRState,
                               K: float) -> tuple[float, float, float, int]:
    """Standard deviations of ``K``, ``B``, ``n`` and the identifiability bits (bit 0 K, 1 B,
    2 n, 3 w0) of a robust flexible method at its estimate ``K``, mapped from its own
    parametrisation."""
    if method == FLEX_KELVIN_VOIGT:
        return ir_std(st1, 0), ir_std(st1, 1), 0.0, ir_flag_mask(st1) | 4  # n = 1 by the model
    if method == FLEX_DOUBLE_STAGE:
        m2 = ir_flag_mask(st2)
        return (K * ir_std(st2, 0),  # from ln K
                ir_std(st1, 1), ir_std(st2, 1),
                (m2 & 1) | (ir_flag_mask(st1) & 2) | ((m2 & 2) << 1))
    return (K * ir_std(st1, 0),  # from ln K
            K * ir_std(st1, 1),  # from B/K
            ir_std(st1, 2), ir_flag_mask(st1))


@njit(cache=True)
def robust_flexible_predict(method: int, st1: IRState, st2: IRState, x: float,
                            xdot: float) -> float:
    """Force [N] a robust flexible estimator predicts at ``(x, xdot)``."""
    K, B, n = robust_flexible_physical(method, st1, st2)
    return contact_force(flexible_contact_model(method), x, xdot, K, B, n)


@njit(cache=True)
def robust_flexible_step(method: int, st1: IRState, st2: IRState, cfg1: IRConfig,
                         cfg2: IRConfig, x: float, xdot: float, F: float) -> bool:
    """Dispatch one update to the selected method."""
    if method == FLEX_DOUBLE_STAGE:
        return double_stage_step(st1, st2, cfg1, cfg2, x, xdot, F)
    if method == FLEX_KELVIN_VOIGT:
        return kelvin_voigt_step(st1, cfg1, x, xdot, F)
    return gauss_newton_step(st1, cfg1, x, xdot, F)


def default_scales(method: int) -> np.ndarray:
    """Natural sizes of each method's parameters, for scaling."""
    if method == FLEX_KELVIN_VOIGT:
        return np.array([1e4, 1e2])  # k [N/m], b [N s/m]
    if method == FLEX_DOUBLE_STAGE:
        return np.array([1e5, 1e4])  # K, B
    return np.array([1.0, 1.0, 1.0, 0.01])  # ln K, B/K [s/m], n, w0 [m]


def flexible_states(
    method: int,
    K0: float,
    B0: float,
    n0: float,
    sigma: float,
    P0: float = 100.0,
    n_range: tuple[float, float] = (0.5, 2.5),
    w0: float | None = None,
) -> tuple[IRState, IRState]:
    """Fresh states ``(stage 1, stage 2)`` of a robust flexible method (stage 2 is used by the
    double-stage method only). ``w0`` adds the object's width as a fourth Gauss-Newton parameter.
    The bounds are the physical range: ``K > 0``, ``B >= 0``, ``n`` in ``n_range``."""
    if not (K0 > 0.0 and B0 >= 0.0):
        raise ValueError(f"initial guess needs K0 > 0 and B0 >= 0, got K0={K0}, B0={B0}")
    scale = default_scales(method)
    if method == FLEX_KELVIN_VOIGT:
        st1 = ir_state([K0, B0], scale, P0, sigma, [1e-9, 0.0], [np.inf, np.inf], MODE_LINEAR)
    elif method == FLEX_DOUBLE_STAGE:
        st1 = ir_state([K0, B0], scale[:2], P0, sigma, [1e-9, 0.0], [np.inf, np.inf],
                       MODE_GRADIENT)
    else:
        theta0 = [math.log(K0), B0 / K0, n0] + ([] if w0 is None else [w0])
        lo = [-np.inf, 0.0, n_range[0]] + ([] if w0 is None else [0.0])
        hi = [np.inf, np.inf, n_range[1]] + ([] if w0 is None else [np.inf])
        st1 = ir_state(theta0, scale[: len(theta0)], P0, sigma, lo, hi, MODE_GRADIENT)
    # stage 2 regresses ln F on [1, ln x]: its noise is the relative force noise, taken at 10 N
    st2 = ir_state([math.log(K0), n0], [1.0, 1.0], P0, sigma / 10.0, [-np.inf, n_range[0]],
                   [np.inf, n_range[1]], MODE_LINEAR)
    return st1, st2




