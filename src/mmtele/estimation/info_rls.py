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
  ``sigma^2``: the Cramer-Rao bound of that window's data. A parameter whose marginal relative
  standard deviation ``sqrt(C_ii) / max(|theta_i|, s_i)`` exceeds ``tol`` is flagged not
  identifiable. The step moves the estimate only along the eigen-directions of ``R`` that are
  determined to ``tol`` (``d = sum_i v_i v_i^T g / w_i`` over them) and holds it along the
  others. A held grip thus still fits the force (the direction ``ln K + n ln x`` is well
  determined) while ``K`` and ``n`` are flagged and do not slide along the ridge.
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
    """Flag identifiability from ``sigma^2 R^-1``, step along the determined eigen-directions of
    ``R``, and project onto ``[lo_s, hi_s]``.

    ``var_s`` receives the scaled marginal variances ``sigma^2 (R^-1)_ii``; ``g`` is cleared.
    Returns False (and leaves ``theta_s`` unchanged) if ``R`` is not positive definite.
    """
    p = theta_s.shape[0]
    w = np.empty(MAX_P)
    V = np.empty((MAX_P, MAX_P))
    ir_eigen(R, w, V)
    for i in range(p):
        if not w[i] > 0.0:
            g[:] = 0.0
            return False
    for j in range(p):
        acc = 0.0
        for i in range(p):
            acc += V[j, i] * V[j, i] / w[i]
        var_s[j] = sigma2 * acc  # C = sigma^2 V diag(1/w) V^T
        ref = max(abs(theta_s[j]), 1.0)  # scaled: s_j is the parameter's natural size
        flags[j] = FLAG_IDENTIFIABLE if math.sqrt(var_s[j]) <= tol * ref else 0
    for i in range(p):
        if sigma2 / w[i] > tol * tol:
            continue  # too little information along v_i: hold
        proj = 0.0
        for k in range(p):
            proj += V[k, i] * g[k]
        proj /= w[i]
        for k in range(p):
            theta_s[k] += V[k, i] * proj  # d = v_i v_i^T g / w_i
    for k in range(p):
        theta_s[k] = min(max(theta_s[k], lo_s[k]), hi_s[k])  # projection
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
