"""The thesis's flexible (gripping) estimator: Hunt-Crossley, log-linearised, single-stage RLS.

Taking the logarithm of ``F = K x^n (1 + (B/K) xdot)`` and using ``ln(1 + u) ~ u`` for small
``u = (B/K) xdot`` (thesis eq. 3 and 10-13, after Haddadi & Hashtrudi-Zaad 2008) gives the linear
regression::

    y = ln F,    phi = [1, xdot, ln x],    theta = [ln K, B/K, n]

solved by the RLS of :mod:`mmtele.estimation.rls`. Its output is ``K = exp(theta_0)``,
``B = theta_1 K``, ``n = theta_2``. The thesis's initial guess is ``K = 50 N/m^n``, ``B = 5``,
``n = 1.3``.

The regression is defined only for ``F > 0`` and ``x > 0``. A sample outside that domain, or one
that is not finite, is skipped and counted; the state is left unchanged and ``log(0)`` is never
formed.

Known limits (docs/design.md, "Estimation"), kept on purpose because this is the baseline: with a
constant grip ``ln x`` hardly moves, so ``ln K`` and ``n ln x`` cannot be told apart and the
estimates wander along a ridge while the force is still fitted; the log transform turns additive
force noise into a biased, non-Gaussian error; the plain RLS winds up under poor excitation. """

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

from mmtele.estimation.rls import rls_update

THESIS_K0 = 50.0
THESIS_B0 = 5.0
THESIS_N0 = 1.3


def thesis_flexible_theta0(
    K0: float = THESIS_K0, B0: float = THESIS_B0, n0: float = THESIS_N0
) -> NDArray[np.float64]:
    """``theta0 = [ln K0, B0/K0, n0]`` from physical initial guesses."""
    if K0 <= 0.0:
        raise ValueError(f"initial stiffness K0 must be > 0, got {K0}")
    return np.array([math.log(K0), B0 / K0, n0])


@njit(cache=True)
def flexible_theta_to_physical(theta: NDArray[np.float64]) -> tuple[float, float, float]:
    """``(K, B, n)`` from ``theta = [ln K, B/K, n]``."""
    K = math.exp(theta[0])
    return K, theta[1] * K, theta[2]


@njit(cache=True)
def thesis_flexible_predict(theta: NDArray[np.float64], x: float, xdot: float) -> float:
    """Force [N] predicted by the log-linear model, ``exp(phi^T theta)``; 0 for ``x <= 0``."""
    if not x > 0.0:
        return 0.0
    return math.exp(theta[0] + theta[1] * xdot + theta[2] * math.log(x))


@njit(cache=True)
def thesis_flexible_step(
    theta: NDArray[np.float64],
    P: NDArray[np.float64],
    phi: NDArray[np.float64],
    counts: NDArray[np.int64],
    x: float,
    xdot: float,
    F: float,
    lam: float,
) -> bool:
    """Fold one sample (penetration ``x`` [m], rate ``xdot`` [m/s], force ``F`` [N]) into the RLS.

    ``phi`` is a work array of shape (3,). ``counts = [used, skipped]`` is updated. Returns
    whether the sample was used.
    """
    if not (math.isfinite(x) and math.isfinite(xdot) and math.isfinite(F)) or x <= 0.0 or F <= 0.0:
        counts[1] += 1
        return False
    phi[0] = 1.0
    phi[1] = xdot
    phi[2] = math.log(x)  # phi = [1, xdot, ln x]
    rls_update(theta, P, phi, math.log(F), lam)  # y = ln F
    counts[0] += 1
    return True


