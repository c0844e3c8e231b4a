"""Recursive least squares in information form, with stabilised forgetting, identifiability,
hold, dead zone, scaling and projection: the robust core the improved estimators share.

State: the scaled estimate ``theta_s = theta / s`` (shape (p,)) and its information matrix
``R`` (shape (p, p)) in the RLS normalisation, ``R = sigma^2 I_F`` with ``I_F`` the Fisher
information: ``R^-1`` is the RLS ``P``, and ``sigma^2 R^-1`` the covariance of the estimate. The
prior is ``R0 = sigma^2 / P0`` for a prior variance ``P0`` of each scaled parameter.

Per tick, with scaled regressors ``phi_s = phi * s`` of the tick's measurements
``y = phi^T theta + e``::

    R     <- lam R + (1 - lam) R0                     stabilised forgetting
    R     <- R + sum_j phi_s,j phi_s,j^T              information of this tick's samples
    g      = sum_j phi_s,j (y_j - phi_j^T theta)       gradient at the current estimate
    theta <- theta + R^-1 g                            (restricted to the identifiable set)

Without forgetting (``lam = 1``) this is exactly RLS from ``theta0`` with ``P0 = R0^-1`` (the
update ``theta += P_k phi e`` with the a-posteriori ``P_k``; Ljung & Soderstrom 1983).

Why this form:

- **Numerical health.** ``R`` is a sum of positive definite and positive semi-definite terms, each
  added symmetrically, so it stays symmetric and positive definite by construction after any number
  of updates; the step solves ``R d = g`` by Cholesky. The covariance-form update ``P - L phi^T P``
  subtracts and can lose definiteness in floating point (the reason for Joseph or UD/Bierman forms
  there); this form never subtracts.
- **No wind-up.** Stabilised forgetting (Kulhavy & Zarrop 1993; Milek & Kraus 1995) forgets toward
  the prior information ``R0`` instead of toward zero, so ``R >= min(1, ...) R0 > 0`` always: under
  poor excitation ``P = R^-1`` is bounded by ``R0^-1`` instead of growing as ``lam^-k``. The
  forgotten information is centred at the current estimate, so an unexcited parameter holds.
- **Identifiability, live.** ``sigma^2 R^-1`` is the covariance of the estimate given the recent
  window (time constant ``1 / (1 - lam)`` samples) and the measurement noise variance
  ``sigma^2``: the Cramer-Rao bound of that window's data. A parameter whose relative standard
  deviation ``sqrt(C_ii) / max(|theta_i|, s_i)`` exceeds ``tol`` is flagged not identifiable,
  and the step is solved with it held at its value (``R_II d_I = g_I``).
- **Dead zone.** A sample whose a-priori error is below ``dead_zone * sigma`` adds information but
  no correction (Egardt 1979), so noise alone does not move a converged estimate.
- **Projection.** The estimate is clipped to the physical box ``[lo, hi]`` after each step.

The inner loops are hand-written for p <= 6 because numpy's per-call overhead (about 1 us per
operation) would cost more than the arithmetic; the compiled update takes about 0.1 us.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

FLAG_IDENTIFIABLE = 1
MAX_P = 6


@njit(cache=True)
def ir_forget(R: NDArray[np.float64], R0: NDArray[np.float64], lam: float) -> None:
    """``R <- lam R + (1 - lam) R0``: stabilised forgetting, once per tick."""
    p = R.shape[0]
    for i in range(p):
        for j in range(p):
            R[i, j] = lam * R[i, j] + (1.0 - lam) * R0[i, j]


@njit(cache=True)
def ir_accumulate(
    R: NDArray[np.float64], g: NDArray[np.float64], phi_s: NDArray[np.float64], e: float,
    weight: float,
) -> None:
    """Add one sample's information ``w phi phi^T`` to ``R`` and its gradient ``w phi e`` to
    ``g`` (``phi_s`` scaled, ``e`` the a-priori error, ``w = 1`` or 0 in the dead zone)."""
    p = R.shape[0]
    for i in range(p):
        g[i] += weight * phi_s[i] * e
        for j in range(i, p):
            v = R[i, j] + phi_s[i] * phi_s[j]
            R[i, j] = v
            R[j, i] = v


@njit(cache=True)
def _cholesky_solve(
    A: NDArray[np.float64], b: NDArray[np.float64], idx: NDArray[np.int64], m: int,
    L: NDArray[np.float64], x: NDArray[np.float64],
) -> bool:
    """Solve ``A[idx, idx] x = b[idx]`` for the first ``m`` indices by Cholesky; False if the
    sub-matrix is not positive definite."""
    for i in range(m):
        for j in range(i + 1):
            s = A[idx[i], idx[j]]
            for k in range(j):
                s -= L[i, k] * L[j, k]
            if i == j:
                if s <= 0.0:
                    return False
                L[i, i] = math.sqrt(s)
            else:
                L[i, j] = s / L[j, j]
    for i in range(m):  # forward: L z = b
        s = b[idx[i]]
        for k in range(i):
            s -= L[i, k] * x[k]
        x[i] = s / L[i, i]
    for i in range(m - 1, -1, -1):  # back: L^T x = z
        s = x[i]
        for k in range(i + 1, m):
            s -= L[k, i] * x[k]
        x[i] = s / L[i, i]
    return True


@njit(cache=True)
def ir_covariance_diag(R: NDArray[np.float64], out: NDArray[np.float64]) -> bool:
    """Diagonal of ``R^-1`` into ``out``; False if ``R`` is not positive definite."""
    p = R.shape[0]
    idx = np.arange(p)
    L = np.zeros((MAX_P, MAX_P))
    x = np.zeros(MAX_P)
    e = np.zeros(p)
    for i in range(p):
        e[:] = 0.0
        e[i] = 1.0
        if not _cholesky_solve(R, e, idx, p, L, x):
            return False
        out[i] = x[i]
    return True


@njit(cache=True)
def ir_step(
    theta_s: NDArray[np.float64],
    R: NDArray[np.float64],
    g: NDArray[np.float64],
    sigma2: float,
    tol: float,
    lo_s: NDArray[np.float64],
    hi_s: NDArray[np.float64],
    flags: NDArray[np.int64],
    var_s: NDArray[np.float64],
) -> bool:
    """Flag identifiability from ``sigma^2 R^-1``, then take the step ``R^-1 g`` over the
    identifiable parameters (the others held) and project onto ``[lo_s, hi_s]``.

    ``var_s`` receives the scaled marginal variances ``sigma^2 (R^-1)_ii``; ``g`` is cleared.
    Returns False (and changes nothing but ``g``) if ``R`` has lost definiteness.
    """
    p = theta_s.shape[0]
    if not ir_covariance_diag(R, var_s):
        g[:] = 0.0
        return False
    idx = np.zeros(p, dtype=np.int64)
    m = 0
    for i in range(p):
        var_s[i] *= sigma2
        ref = max(abs(theta_s[i]), 1.0)  # scaled: s_i is the parameter's natural size
        if math.sqrt(var_s[i]) <= tol * ref:
            flags[i] = FLAG_IDENTIFIABLE
            idx[m] = i
            m += 1
        else:
            flags[i] = 0
    if m > 0:
        L = np.zeros((MAX_P, MAX_P))
        d = np.zeros(MAX_P)
        if _cholesky_solve(R, g, idx, m, L, d):
            for k in range(m):
                i = idx[k]
                v = theta_s[i] + d[k]
                theta_s[i] = min(max(v, lo_s[i]), hi_s[i])  # projection
    g[:] = 0.0
    return True


class InformationRLS:
    """Object form of the core for one linear regression ``y = phi^T theta``.

    Ports: inputs ``phi`` shape (p,) and ``y``; outputs ``theta`` shape (p,), the flags of
    identifiable parameters and their marginal variances.
    """

    def __init__(
        self,
        theta0: NDArray[np.float64] | list[float],
        scale: NDArray[np.float64] | list[float] | None = None,
        P0: float = 1e4,
        lam: float = 1.0,
        sigma: float = 1.0,
        tol: float = 0.05,
        dead_zone: float = 0.0,
        lo: NDArray[np.float64] | list[float] | None = None,
        hi: NDArray[np.float64] | list[float] | None = None,
    ) -> None:
        theta0 = np.asarray(theta0, dtype=float)
        p = theta0.size
        if not 1 <= p <= MAX_P:
            raise ValueError(f"1 to {MAX_P} parameters, got {p}")
        if not 0.0 < lam <= 1.0:
            raise ValueError(f"forgetting factor lam must lie in (0, 1], got {lam}")
        self.s = np.ones(p) if scale is None else np.asarray(scale, dtype=float)
        self.theta_s = theta0 / self.s
        self.sigma2 = sigma * sigma
        self.R0 = np.eye(p) * (self.sigma2 / P0)  # prior variance P0 of each scaled parameter
        self.R = self.R0.copy()
        self.g = np.zeros(p)
        self.lam = lam
        self.tol = tol
        self.dead_zone = dead_zone
        self.lo_s = np.full(p, -np.inf) if lo is None else np.asarray(lo, float) / self.s
        self.hi_s = np.full(p, np.inf) if hi is None else np.asarray(hi, float) / self.s
        self.flags = np.zeros(p, dtype=np.int64)
        self.var_s = np.zeros(p)

    @property
    def theta(self) -> NDArray[np.float64]:
        return np.asarray(self.theta_s * self.s)

    @property
    def variance(self) -> NDArray[np.float64]:
        """Marginal variances of ``theta`` in its own units."""
        return np.asarray(self.var_s * self.s**2)

    def update(self, phi: NDArray[np.float64], y: float) -> float:
        """Fold in one sample; returns the a-priori error. NaN input changes nothing."""
        phi = np.asarray(phi, dtype=float)
        if not (np.all(np.isfinite(phi)) and math.isfinite(y)):
            return float("nan")
        e = float(y - phi @ self.theta)
        ir_forget(self.R, self.R0, self.lam)
        w = 0.0 if abs(e) < self.dead_zone * math.sqrt(self.sigma2) else 1.0
        ir_accumulate(self.R, self.g, phi * self.s, e, w)
        ir_step(self.theta_s, self.R, self.g, self.sigma2, self.tol, self.lo_s, self.hi_s,
                self.flags, self.var_s)
        return e
