"""The physical limit of estimation: Cramer-Rao bounds for the scenario's excitation and noise,
and the model's force error at the true state.

For measurements ``y_k = f(u_k; theta) + e_k`` with white Gaussian noise ``e_k ~ N(0, sigma^2)``
and the inputs ``u_k`` known exactly, the Fisher information of ``theta`` is
``I = sum_k J_k J_k^T / sigma^2`` with ``J_k = df/dtheta`` at the true ``theta`` (Kay 1993,
ch. 3), and every unbiased estimator has ``cov(theta_hat) >= I^-1``. Here:

- **inertial**: ``F_j = m (a_j - g_j) (+ b_j)`` per axis, with the true accelerations and the wrist
  sensor's white noise: the bound of ``m`` (and the biases);
- **flexible**: the contact model (:mod:`mmtele.models.contact`), ``F1 = K x1^n + B x1^n x1dot``
  for Hunt-Crossley, with the true penetration of finger 1 (which the
  estimator does not know: it sees the width, not the object's shift) and the finger sensor's
  white noise: the bound of ``[K, B, n]``.

Knowing the inputs exactly makes these bounds lower bounds for our estimators, which see noisy,
filtered inputs. A parameter whose bound is large against its value is not identifiable from the
data, whatever the estimator.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from mmtele.models.contact import CONTACT_HUNT_CROSSLEY, CONTACT_KELVIN_VOIGT, contact_jacobians
from mmtele.models.inertial import GRAVITY_W


def _inverse_diag(info: NDArray[np.float64]) -> NDArray[np.float64]:
    try:
        return np.diag(np.linalg.inv(info))
    except np.linalg.LinAlgError:
        return np.full(info.shape[0], np.inf)


def inertial_crlb(a_W: NDArray[np.float64], sigma: float, bias: bool = True,
                  bias_prior_var: float | None = None,
                  weights: NDArray[np.float64] | None = None) -> dict[str, float]:
    """Bound of ``m`` (and per-axis biases) from true accelerations ``a_W`` (N, 3) and white
    force noise ``sigma`` [N] per axis. Returns variances.

    ``bias_prior_var`` [N^2] adds a prior on each bias (the Bayesian bound of Van Trees 1968),
    for estimators that carry one: without it ``m`` and ``b_z`` are separated only by the
    horizontal motion. ``weights`` (N,) weight the samples, for the bound of an estimator that
    forgets (weights ``lam^(N-1-k)``)."""
    phi_m = np.asarray(a_W, float) - GRAVITY_W  # (N, 3)
    if weights is not None:
        phi_m = phi_m * np.sqrt(np.asarray(weights, float))[:, None]
    n_eff = float(np.sum(weights)) if weights is not None else float(phi_m.shape[0])
    root_w = np.sqrt(np.asarray(weights, float)) if weights is not None else None
    if bias:
        info = np.zeros((4, 4))
        info[0, 0] = np.sum(phi_m**2)
        for j in range(3):
            col = phi_m[:, j] * (root_w if root_w is not None else 1.0)
            info[0, 1 + j] = info[1 + j, 0] = np.sum(col)
            info[1 + j, 1 + j] = n_eff
    else:
        info = np.array([[np.sum(phi_m**2)]])
    info = info / sigma**2
    if bias and bias_prior_var is not None:
        info[1:, 1:] += np.eye(3) / bias_prior_var
    var = _inverse_diag(info)
    out = {"m": float(var[0])}
    if bias:
        out.update({f"b_{ax}": float(var[1 + j]) for j, ax in enumerate("xyz")})
    return out


def inertial_axis_crlb(a: NDArray[np.float64], g: float, sigma: float) -> float:
    """Bound of ``m`` from one axis alone (the thesis's per-axis model)."""
    return float(sigma**2 / np.sum((np.asarray(a, float) - g) ** 2))


def flexible_crlb(x: NDArray[np.float64], xdot: NDArray[np.float64], K: float, B: float,
                  n: float, sigma: float, model: int = CONTACT_HUNT_CROSSLEY) -> dict[str, float]:
    """Bound of ``[K, B, n]`` of contact ``model`` from the true penetration and its rate and
    white force noise ``sigma`` [N]. Returns variances (``n``: 0 for Kelvin-Voigt, whose exponent
    is fixed)."""
    J = contact_jacobians(model, x, xdot, K, B, n)
    if model == CONTACT_KELVIN_VOIGT:
        var = _inverse_diag(J[:, :2].T @ J[:, :2] / sigma**2)
        return {"K": float(var[0]), "B": float(var[1]), "n": 0.0}
    var = _inverse_diag(J.T @ J / sigma**2)
    return {"K": float(var[0]), "B": float(var[1]), "n": float(var[2])}
