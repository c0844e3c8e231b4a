"""RLS against batch least squares; the thesis estimators on exciting and bad data."""

from __future__ import annotations

import math

import numpy as np
import pytest

from blocks import ThesisFlexibleEstimator, ThesisInertialEstimator
from mmtele.estimation import RecursiveLeastSquares


def test_rls_without_forgetting_equals_batch_least_squares() -> None:
    rng = np.random.default_rng(1)
    n, p = 500, 4
    Phi = rng.standard_normal((n, p))
    theta_true = np.array([1.5, -2.0, 0.3, 4.0])
    y = Phi @ theta_true + 0.1 * rng.standard_normal(n)
    theta0 = rng.standard_normal(p)
    p0 = 1e4
    rls = RecursiveLeastSquares(theta0, P0=p0, lam=1.0)
    for k in range(n):
        rls.update(Phi[k], y[k])
    # RLS from (theta0, P0) minimises |y - Phi theta|^2 + |theta - theta0|^2 / p0 exactly
    A = Phi.T @ Phi + np.eye(p) / p0
    batch = np.linalg.solve(A, Phi.T @ y + theta0 / p0)
    np.testing.assert_allclose(rls.theta, batch, rtol=1e-10, atol=1e-10)
    np.testing.assert_allclose(rls.P, np.linalg.inv(A), rtol=1e-8, atol=1e-14)
    # and, with a diffuse prior, ordinary least squares
    ols, *_ = np.linalg.lstsq(Phi, y, rcond=None)
    np.testing.assert_allclose(rls.theta, ols, rtol=1e-5)


def test_rls_with_forgetting_equals_weighted_batch() -> None:
    rng = np.random.default_rng(2)
    n, p, lam = 300, 3, 0.98
    Phi = rng.standard_normal((n, p))
    y = Phi @ np.array([1.0, 2.0, 3.0]) + 0.05 * rng.standard_normal(n)
    rls = RecursiveLeastSquares(np.zeros(p), P0=1e3, lam=lam)
    for k in range(n):
        rls.update(Phi[k], y[k])
    w = lam ** np.arange(n - 1, -1, -1)
    A = (Phi * w[:, None]).T @ Phi + lam**n * np.eye(p) / 1e3
    batch = np.linalg.solve(A, (Phi * w[:, None]).T @ y)
    np.testing.assert_allclose(rls.theta, batch, rtol=1e-10, atol=1e-10)


def test_rls_rejects_bad_configuration() -> None:
    with pytest.raises(ValueError, match="forgetting"):
        RecursiveLeastSquares([0.0], lam=1.5)
    with pytest.raises(ValueError, match="P0"):
        RecursiveLeastSquares([0.0, 0.0], P0=np.eye(3))


def _squeeze(n: int = 4000, h: float = 1e-3) -> tuple[np.ndarray, np.ndarray]:
    t = np.arange(n) * h
    x = 0.003 + 0.0015 * np.sin(2 * np.pi * 0.5 * t)
    xdot = 0.0015 * 2 * np.pi * 0.5 * np.cos(2 * np.pi * 0.5 * t)
    return x, xdot


def test_thesis_flexible_recovers_parameters_from_exciting_noise_free_data() -> None:
    K, B, n = 8.0e4, 2.4e4, 1.5
    x, xdot = _squeeze()
    # noise-free data of the model the estimator assumes: F = K x^n exp((B/K) xdot)
    F = K * x**n * np.exp((B / K) * xdot)
    est = ThesisFlexibleEstimator(P0=1e8, lam=1.0)
    for xk, vk, Fk in zip(x, xdot, F, strict=True):
        assert est.update(xk, vk, Fk)
    K_hat, B_hat, n_hat = est.physical
    assert K_hat == pytest.approx(K, rel=1e-4)
    assert B_hat == pytest.approx(B, rel=1e-3)
    assert n_hat == pytest.approx(n, rel=1e-5)
    assert est.skipped == 0


def test_thesis_flexible_on_hunt_crossley_data_is_biased_only_by_the_log_approximation() -> None:
    K, B, n = 8.0e4, 2.4e4, 1.5
    x, xdot = _squeeze()
    F = K * x**n + B * x**n * xdot
    est = ThesisFlexibleEstimator(P0=1e4, lam=1.0)
    for xk, vk, Fk in zip(x, xdot, F, strict=True):
        est.update(xk, vk, Fk)
    K_hat, B_hat, n_hat = est.physical
    # ln(1 + u) ~ u with |u| = (B/K)|xdot| < 3e-3 here: K and n stay within 0.1 %
    assert K_hat == pytest.approx(K, rel=1e-3)
    assert n_hat == pytest.approx(n, rel=1e-3)


def test_thesis_flexible_skips_samples_outside_its_domain() -> None:
    est = ThesisFlexibleEstimator()
    theta, P = est.theta.copy(), est.P.copy()
    for x, xdot, F in [(0.0, 0.0, 5.0), (-1e-3, 0.0, 5.0), (0.003, 0.0, 0.0),
                       (0.003, 0.0, -1.0), (math.nan, 0.0, 5.0), (0.003, math.inf, 5.0),
                       (0.003, 0.0, math.nan)]:
        assert not est.update(x, xdot, F)
    assert est.skipped == 7 and est.used == 0
    np.testing.assert_array_equal(est.theta, theta)
    np.testing.assert_array_equal(est.P, P)
    assert est.predict(-1e-3, 0.0) == 0.0


def test_thesis_flexible_defaults_are_the_thesis_guess() -> None:
    K, B, n = ThesisFlexibleEstimator().physical
    assert (K, B, n) == pytest.approx((50.0, 5.0, 1.3))


def test_thesis_inertial_recovers_mass_from_exciting_noise_free_data() -> None:
    m = 0.42
    est = ThesisInertialEstimator(m0=0.305, lam=1.0, P0=1e6)
    t = np.arange(3000) * 1e-3
    for tk in t:
        a = np.array([np.sin(3 * tk), np.cos(2 * tk), 0.3 * np.sin(5 * tk)])
        est.update(a, m * (a - est.g_W))
    np.testing.assert_allclose(est.m_hat, m, rtol=1e-8)
    np.testing.assert_allclose(est.predict(np.zeros(3)), [0, 0, m * 9.81], rtol=1e-8)


def test_thesis_inertial_skips_non_finite_samples_per_axis() -> None:
    est = ThesisInertialEstimator()
    before = est.m_hat.copy()
    est.update(np.array([math.nan, 0.1, 0.0]), np.array([0.0, math.inf, 2.99]))
    assert est.counts[0, 1] == 1 and est.counts[1, 1] == 1 and est.counts[2, 0] == 1
    assert est.m_hat[0] == before[0] and est.m_hat[1] == before[1]
