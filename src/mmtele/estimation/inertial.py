"""The thesis's inertial estimator: one scalar RLS per axis on ``F = m (a - g)``.

For each axis ``j`` of the world frame (thesis eq. 4 and 6)::

    y = F_j,    phi = a_j - g_j,    theta = m_j

so three independent mass estimates come out, one per axis. The thesis's initial guess is
``m = 0.305 kg``. A sample that is not finite is skipped and counted, per axis.

Known limits (DESIGN.md section 5), kept on purpose because this is the baseline: on a horizontal
axis at low frequency ``m a`` falls below the sensor's noise and bias, and the per-axis RLS then
bends ``m_j`` to fit them; force and acceleration pass through different filter chains (one
low-pass against low-pass, difference, low-pass), so their phases differ.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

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


class ThesisInertialEstimator:
    """Object form of :func:`thesis_inertial_step`.

    Ports: inputs acceleration ``a_W`` [m/s^2] and wrist force ``F_W`` [N], shape (3,); output
    the per-axis mass estimate ``m_hat`` [kg], shape (3,).
    """

    def __init__(
        self,
        m0: float = THESIS_M0,
        P0: float = 1.0,
        lam: float = 0.9998,
        g_W: NDArray[np.float64] | None = None,
    ) -> None:
        self.m_hat = np.full(3, float(m0))
        self.P = np.full(3, float(P0))
        self.lam = lam
        self.g_W = np.array([0.0, 0.0, -9.81]) if g_W is None else np.asarray(g_W, float)
        self.counts = np.zeros((3, 2), dtype=np.int64)

    def update(self, a_W: NDArray[np.float64], F_W: NDArray[np.float64]) -> None:
        """Fold in one sample of acceleration and force."""
        thesis_inertial_step(
            self.m_hat,
            self.P,
            self.counts,
            np.asarray(a_W, dtype=np.float64),
            np.asarray(F_W, dtype=np.float64),
            self.g_W,
            self.lam,
        )

    def predict(self, a_W: NDArray[np.float64]) -> NDArray[np.float64]:
        """Force [N], shape (3,), the current per-axis masses predict."""
        return np.asarray(self.m_hat * (np.asarray(a_W, dtype=float) - self.g_W))
