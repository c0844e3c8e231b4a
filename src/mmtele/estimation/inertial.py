"""Inertial estimators: the thesis's per-axis RLS on ``F = m (a - g)``, and one mass with sensor
bias from all three axes on the information-form core (:func:`mass_bias_step`).

For each axis ``j`` of the world frame (thesis eq. 4 and 6)::

    y = F_j,    phi = a_j - g_j,    theta = m_j

so three independent mass estimates come out, one per axis. The thesis's initial guess is
``m = 0.305 kg``. A sample that is not finite is skipped and counted, per axis.

Known limits (docs/design.md, "Estimation"), kept on purpose because this is the baseline: on a
horizontal axis at low frequency ``m a`` falls below the sensor's noise and bias, and the per-axis
RLS then bends ``m_j`` to fit them; force and acceleration pass through different filter chains (one
low-pass against low-pass, difference, low-pass), so their phases differ. """

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

from mmtele.estimation.flexible_robust import OFF_SAMPLES, SETTLED_SIGMAS, WATCH_FILL
from mmtele.estimation.info_rls import (
    MODE_LINEAR,
    IRConfig,
    IRState,
    ir_add,
    ir_begin,
    ir_end,
    ir_state,
)
from mmtele.estimation.rls import rls_scalar_update

THESIS_M0 = 0.305


@njit(cache=True)
def thesis_inertial_step(
    m_hat: NDArray[np.float64],
    P: NDArray[np.float64],
    counts: NDArray[np.int64],
    a_W: NDArray[np.float64],
    F_W: NDArray[np.float64],
    g_W: NDArray[np.float64],
    lam: float,
) -> None:
    """Fold one sample into each axis's RLS.

    ``m_hat`` shape (3,) [kg] and ``P`` shape (3,) are updated in place; ``a_W`` [m/s^2] and
    ``F_W`` [N] shape (3,); ``counts`` shape (3, 2) holds ``[used, skipped]`` per axis.
    """
    for j in range(3):
        phi = a_W[j] - g_W[j]  # phi = a - g
        if not (math.isfinite(phi) and math.isfinite(F_W[j])):
            counts[j, 1] += 1
            continue
        rls_scalar_update(m_hat, P, j, phi, F_W[j], lam)  # y = F = m phi
        counts[j, 0] += 1




INERT_THESIS = 0
INERT_MASS_BIAS = 1
INERT_METHODS = {"thesis": INERT_THESIS, "mass_bias": INERT_MASS_BIAS}
MW_SUM, MW_N, MW_OFF, MW_RESETS, MW_SIZE = range(5)  # the mass watch's layout
MASS_SETTLED_FLOOR = 0.005
"""A mass that stays within this fraction of its own average over the estimator's window has
settled, however small its standard deviation: half the 1 % band a mass is judged in. On a
MuJoCo block carried in circles under 0.1 N of wrist noise per axis, the mass moved 1.6 % within
a second of the motion's onset with a standard deviation of 0.3 %, and the information rule alone
kept it flagged at 1.75 % off (891 ticks flagged outside 1 %; none with this rule)."""


def mass_bias_state(m0: float, sigma: float, P0: float = 100.0, bias: bool = True,
                    m_max: float = 100.0) -> IRState:
    """A fresh state of :func:`mass_bias_step`: ``[m, b_x, b_y, b_z]`` (or ``[m]``), with
    ``m`` in ``(0, m_max]`` and free biases. Scales: 1 kg and 0.1 N."""
    if bias:
        return ir_state([m0, 0.0, 0.0, 0.0], [1.0, 0.1, 0.1, 0.1], P0, sigma,
                        [1e-6, -np.inf, -np.inf, -np.inf], [m_max, np.inf, np.inf, np.inf],
                        MODE_LINEAR)
    return ir_state([m0], [1.0], P0, sigma, [1e-6], [m_max], MODE_LINEAR)


@njit(cache=True)
def mass_bias_step(st: IRState, cfg: IRConfig, a_W: NDArray[np.float64],
                   F_W: NDArray[np.float64], g_W: NDArray[np.float64],
                   accel_gate: float = 0.0) -> int:
    """One mass from all three axes, with a constant sensor bias per axis::

        F_j = m (a_j - g_j) + b_j,   j = x, y, z,   theta = [m, b_x, b_y, b_z]

    The three axes are three samples of one regression, folded in per tick; an axis whose sample
    is not finite is skipped and counted. The update is excitation-aware in two ways. An
    acceleration below ``accel_gate`` [m/s^2] (set it a few times the acceleration's noise) is
    taken as zero: at rest the measured acceleration is only noise, and regressing force noise on
    it would move ``m`` without information about it (an excitation gate on the regressor). And the
    core's eigen-direction hold then finds that at rest only ``m 9.81 + b_z`` is determined, so
    ``m`` and ``b_z`` are flagged and held instead of drifting. Returns the number of axes used.
    """
    used = 0
    with_bias = st.theta_s.shape[0] == 4
    ir_begin(st, cfg)
    for j in range(3):
        if not (math.isfinite(a_W[j]) and math.isfinite(F_W[j])):
            st.counts[1] += 1
            continue
        a = a_W[j] if abs(a_W[j]) >= accel_gate else 0.0  # excitation gate
        phi = a - g_W[j]
        pred = st.theta_s[0] * st.s[0] * phi
        st.phi_s[0] = phi * st.s[0]
        if with_bias:
            for i in range(3):
                st.phi_s[1 + i] = st.s[1 + i] if i == j else 0.0
            pred += st.theta_s[1 + j] * st.s[1 + j]
        ir_add(st, cfg, F_W[j] - pred)  # e = F - (m (a - g) + b)
        used += 1
    ir_end(st, cfg)
    return used


@njit(cache=True)
def mass_settled_flags(mw: NDArray[np.float64], lam: float, m: float, std: float, flags: int,
                       resets: int) -> int:
    """The identifiability bits ``flags`` of ``mass_bias`` with the mass's bit (0) cleared until
    ``m`` [kg] has settled, after the watch ``mw`` (``MW_*``) has taken it: within
    ``SETTLED_SIGMAS`` of its standard deviation ``std`` [kg], or :data:`MASS_SETTLED_FLOOR`, of
    its own average over the estimator's window (forgetting ``lam``). The information rule
    says the data determine the mass; a mass that the motion's onsets pull back and forth faster
    than its deviation allows (a soft block that is not rigid under the hand's acceleration) is
    not settled, and the bit says so. The average starts afresh after a reset (``resets``, the
    estimator's count) and after ``OFF_SAMPLES`` ticks in a row without the information's bit,
    as :func:`mmtele.estimation.flexible_robust.settled_flags` does."""
    mw[MW_OFF] = 0.0 if flags & 1 else mw[MW_OFF] + 1.0
    if resets != mw[MW_RESETS] or mw[MW_OFF] > OFF_SAMPLES:  # the average starts afresh
        mw[MW_SUM] = mw[MW_N] = 0.0
        mw[MW_RESETS] = resets
    if math.isfinite(m):
        mw[MW_SUM] = lam * mw[MW_SUM] + (1.0 - lam) * m  # the window's average of m
        mw[MW_N] = lam * mw[MW_N] + (1.0 - lam)
    if mw[MW_N] < WATCH_FILL:
        return flags & ~1  # too few samples yet to have an average
    avg = mw[MW_SUM] / mw[MW_N]
    if not abs(m - avg) <= max(SETTLED_SIGMAS * std, MASS_SETTLED_FLOOR * abs(avg)):
        flags &= ~1
    return flags


@njit(cache=True)
def mass_bias_predict(st: IRState, a_W: NDArray[np.float64], g_W: NDArray[np.float64],
                      out: NDArray[np.float64]) -> None:
    """Force [N], shape (3,), the estimate predicts: ``m (a - g) + b``."""
    m = st.theta_s[0] * st.s[0]
    for j in range(3):
        out[j] = m * (a_W[j] - g_W[j])
        if st.theta_s.shape[0] == 4:
            out[j] += st.theta_s[1 + j] * st.s[1 + j]
