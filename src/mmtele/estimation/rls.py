"""Recursive least squares with a forgetting factor (the thesis's eq. 7-9; Ljung 1987, ch. 11).

For the linear regression ``y = phi^T theta + e`` with forgetting factor ``lam`` in (0, 1]::

    L     = P phi / (lam + phi^T P phi)          (7)
    P    <- (P - L phi^T P) / lam                 (8)
    theta <- theta + L (y - phi^T theta)          (9)

``theta`` shape (p,), ``P`` shape (p, p) (the scaled parameter covariance), ``phi`` shape (p,).
With ``lam = 1`` and ``P0 = I / eps`` for small ``eps`` the recursion equals batch least squares on
all samples seen; ``tests/test_estimation.py`` checks that to 1e-10.

The update is this plain textbook form, the thesis's. It is kept as the faithful baseline: under
poor excitation and ``lam < 1`` its ``P`` grows without bound in the unexcited directions
("covariance wind-up"), which is one reason the thesis's flexible estimates wandered.

Why a hand-written loop: numpy's per-call overhead (about 1 us per array operation) makes a numpy
RLS of three parameters cost 6-7 us per update, padasip's ``FilterRLS`` about 8.5 us. The numba
loop below runs the same arithmetic in under 1 us from Python and 0.05 us inside the compiled
simulation loop (``benchmarks/run.py``).
"""

from __future__ import annotations

import numpy as np
from numba import njit
from numpy.typing import NDArray


@njit(cache=True)
def rls_update(
    theta: NDArray[np.float64],
    P: NDArray[np.float64],
    phi: NDArray[np.float64],
    y: float,
    lam: float,
) -> float:
    """One RLS update in place; returns the a-priori error ``y - phi^T theta``."""
    p = theta.shape[0]
    Pphi = np.empty(p)
    e = y
    den = lam
    for i in range(p):
        acc = 0.0
        for j in range(p):
            acc += P[i, j] * phi[j]
        Pphi[i] = acc
        e -= phi[i] * theta[i]
        den += phi[i] * acc
    for i in range(p):
        L_i = Pphi[i] / den  # L = P phi / (lam + phi' P phi)
        theta[i] += L_i * e  # theta += L e
        for j in range(p):
            P[i, j] = (P[i, j] - L_i * Pphi[j]) / lam  # P = (P - L phi' P) / lam
    return e


@njit(cache=True)
def rls_scalar_update(
    theta: NDArray[np.float64], P: NDArray[np.float64], i: int, phi: float, y: float, lam: float
) -> float:
    """RLS update of the one-parameter model ``y = phi theta[i]``; returns the a-priori error."""
    e = y - phi * theta[i]
    L = P[i] * phi / (lam + phi * P[i] * phi)  # L = P phi / (lam + phi P phi)
    theta[i] += L * e
    P[i] = (P[i] - L * phi * P[i]) / lam  # P = (P - L phi P) / lam
    return e


class RecursiveLeastSquares:
    """RLS estimator object holding ``theta`` and ``P``.

    Ports: inputs regressor ``phi`` shape (p,) and measurement ``y`` (scalar); output the
    estimate ``theta`` shape (p,) and the a-priori error.
    """

    def __init__(
        self,
        theta0: NDArray[np.float64] | list[float],
        P0: NDArray[np.float64] | float = 1e3,
        lam: float = 1.0,
    ) -> None:
        if not 0.0 < lam <= 1.0:
            raise ValueError(f"forgetting factor lam must lie in (0, 1], got {lam}")
        self.theta = np.array(theta0, dtype=np.float64)
        p = self.theta.shape[0]
        P0_arr = np.asarray(P0, dtype=np.float64)
        self.P = P0_arr * np.eye(p) if P0_arr.ndim == 0 else np.array(P0_arr)
        if self.P.shape != (p, p):
            raise ValueError(f"P0 must be a scalar or shape ({p}, {p}), got {self.P.shape}")
        self.lam = lam

    def update(self, phi: NDArray[np.float64], y: float) -> float:
        """Fold in one sample; returns the a-priori prediction error."""
        return float(rls_update(self.theta, self.P, np.asarray(phi, dtype=np.float64), y, self.lam))
