"""The information-form RLS core: equals batch least squares, stays healthy, holds what it
cannot identify."""

from __future__ import annotations

import numpy as np
import pytest

from blocks import InformationRLS
from mmtele.estimation.info_rls import ir_accumulate, ir_forget, ir_step


def test_equals_batch_least_squares_without_forgetting() -> None:
    rng = np.random.default_rng(3)
    n, p = 400, 3
    Phi = rng.standard_normal((n, p)) * np.array([1e-3, 1.0, 1e3])  # badly scaled on purpose
    theta = np.array([2e3, -1.0, 5e-4])
    y = Phi @ theta + 0.01 * rng.standard_normal(n)
    scale = np.array([1e3, 1.0, 1e-3])
    est = InformationRLS(np.zeros(p), scale=scale, P0=1e6, lam=1.0, sigma=1.0, tol=np.inf)
    for k in range(n):
        est.update(Phi[k], y[k])
    Phis = Phi * scale
    A = Phis.T @ Phis + np.eye(p) / 1e6
    batch = np.linalg.solve(A, Phis.T @ y) * scale
    np.testing.assert_allclose(est.theta, batch, rtol=1e-10)


def test_stays_symmetric_positive_definite_over_two_million_updates() -> None:
    from numba import njit

    @njit(cache=False)
    def run(n, theta_s, R, R0, b, lo, hi, flags, var):  # type: ignore[no-untyped-def]
        phi = np.zeros(3)
        seed = 12345
        for _ in range(n):
            seed = (1103515245 * seed + 12345) % 2147483648  # cheap LCG, deterministic
            u = seed / 2147483648.0
            phi[0] = 1.0
            phi[1] = 1e-4 * (u - 0.5)  # a nearly unexcited direction
            phi[2] = -5.8 + 1e-3 * (u - 0.5)
            ir_forget(R, b, R0, theta_s, 0.999)
            ir_accumulate(R, b, phi, 2.5 + 1e-3 * (u - 0.5))
            ir_step(theta_s, R, b, 1e-6, 0.05, lo, hi, flags, var)

    theta_s = np.array([3.9, 0.1, 1.3])
    R0 = np.eye(3) / 100.0
    R = R0.copy()
    b = R0 @ theta_s
    lo, hi = np.full(3, -np.inf), np.full(3, np.inf)
    flags = np.zeros(3, dtype=np.int64)
    var = np.zeros(3)
    run(2_000_000, theta_s, R, R0, b, lo, hi, flags, var)  # 2000 times its memory
    np.testing.assert_array_equal(R, R.T)
    # lam R + (1 - lam) R0 >= R0 whenever R >= R0, and R starts at R0
    assert np.linalg.eigvalsh(R).min() >= R0[0, 0] * (1 - 1e-9)
    np.linalg.cholesky(R)
    assert np.all(np.isfinite(theta_s)) and np.all(np.abs(theta_s) < 1e3)


def test_unexcited_parameter_is_flagged_and_held() -> None:
    rng = np.random.default_rng(4)
    est = InformationRLS([1.0, 1.0], P0=1.0, lam=0.99, sigma=0.01, tol=0.05)
    for _ in range(3000):  # only the first regressor is excited
        phi = np.array([rng.standard_normal(), 0.0])
        est.update(phi, 3.0 * phi[0] + 0.01 * rng.standard_normal())
    assert est.flags.tolist() == [1, 0]
    assert est.theta[0] == pytest.approx(3.0, rel=1e-2)
    assert est.theta[1] == 1.0  # held exactly at its value
    # bounded by the prior, at the noise taken from the data: no wind-up
    from mmtele.estimation.info_rls import ir_sigma2

    assert est.variance[1] <= 1.0 * ir_sigma2(est.st, est.cfg) / est.cfg.sigma2 + 1e-9


def test_projection_and_bad_samples() -> None:
    est = InformationRLS([1.0], P0=1e6, lam=1.0, tol=np.inf, lo=[0.5], hi=[2.0])
    for _ in range(50):
        est.update(np.array([1.0]), 10.0)
    assert est.theta[0] == 2.0
    before = (est.theta.copy(), est.R.copy())
    assert np.isnan(est.update(np.array([np.nan]), 1.0))
    assert np.isnan(est.update(np.array([1.0]), np.inf))
    np.testing.assert_array_equal(est.theta, before[0])
    np.testing.assert_array_equal(est.R, before[1])


def test_dead_zone_keeps_a_converged_estimate_stiller() -> None:
    spread = []
    for dz in (0.0, 3.0):
        rng = np.random.default_rng(5)
        est = InformationRLS([2.0], P0=1.0, lam=0.99, sigma=0.1, tol=np.inf, dead_zone=dz)
        track = []
        for _ in range(3000):
            est.update(np.array([1.0]), 2.0 + 0.1 * rng.standard_normal())
            track.append(est.theta[0])
        spread.append(np.std(track[1000:]))
    assert spread[1] < 0.4 * spread[0]  # 3.7 times stiller at 3 sigma


def test_jacobi_eigen_matches_numpy() -> None:
    from mmtele.estimation.info_rls import MAX_P, ir_eigen

    rng = np.random.default_rng(6)
    for p in (1, 2, 3, 4, 6):
        A = rng.standard_normal((p, p))
        R = A @ A.T + np.diag(10.0 ** rng.uniform(-6, 6, p))  # wide spread of eigenvalues
        w = np.empty(MAX_P)
        V = np.empty((MAX_P, MAX_P))
        ir_eigen(R, w, V)
        np.testing.assert_allclose(np.sort(w[:p]), np.linalg.eigvalsh(R), rtol=1e-10)
        recon = V[:p, :p] @ np.diag(w[:p]) @ V[:p, :p].T
        np.testing.assert_allclose(recon, R, rtol=1e-10, atol=1e-10 * np.abs(R).max())


def test_ridge_fits_the_combination_and_holds_the_rest() -> None:
    """y = a + b c with c nearly constant: a + b c is determined, a and b separately are not."""
    rng = np.random.default_rng(7)
    est = InformationRLS([0.0, 0.0], P0=1.0, lam=0.999, sigma=0.01, tol=0.05)
    for _ in range(20_000):
        c = -5.8 + 1e-4 * rng.standard_normal()
        est.update(np.array([1.0, c]), 2.5 + 0.01 * rng.standard_normal())
    a, b = est.theta
    assert a + b * -5.8 == pytest.approx(2.5, abs=2e-3)
    assert est.flags.tolist() == [0, 0]
    start = est.theta.copy()
    for _ in range(60_000):  # another minute at 1 kHz of the same poor excitation
        c = -5.8 + 1e-4 * rng.standard_normal()
        est.update(np.array([1.0, c]), 2.5 + 0.01 * rng.standard_normal())
    np.testing.assert_allclose(est.theta, start, atol=0.01)  # no wandering along the ridge


def test_change_detection_waits_until_the_estimate_has_fitted_the_data() -> None:
    """From a guess far off, the first errors are far above the threshold: an unarmed detector
    would read them as a change and reset the estimate back to the guess's prior again and
    again. Armed only once the estimate has fitted, it resets only at the real change."""
    from mmtele.estimation.info_rls import ALARM_MEAN

    rng = np.random.default_rng(7)
    est = InformationRLS([0.0, 0.0], P0=1e-3, lam=0.995, sigma=0.1, tol=np.inf,
                         reset_threshold=100.0)
    truth = np.array([5.0, -3.0])
    peak, resets_at = 0.0, []
    for k in range(6000):
        if k == 3000:
            truth = np.array([1.0, 2.0])  # the object changes
        phi = rng.standard_normal(2)
        before = est.resets
        est.update(phi, float(phi @ truth) + 0.1 * rng.standard_normal())
        if k < 3000:
            peak = max(peak, float(est.st.alarm[ALARM_MEAN]))
        if est.resets != before:
            resets_at.append(k)
        if k == 2999:
            np.testing.assert_allclose(est.theta, [5.0, -3.0], atol=0.02)
    assert peak > 100.0  # converging, the errors were far above the threshold
    assert resets_at and 3000 <= resets_at[0] < 3100 and resets_at[-1] < 3300, resets_at
    np.testing.assert_allclose(est.theta, [1.0, 2.0], atol=0.02)


def _stationary_run(seed: int, declared: float, true_noise: float, n: int = 6000,
                    reset_threshold: float = 100.0) -> InformationRLS:
    rng = np.random.default_rng(seed)
    est = InformationRLS([0.0, 0.0], P0=1e2, lam=0.9998, sigma=declared, tol=np.inf,
                         reset_threshold=reset_threshold)
    truth = np.array([5.0, -3.0])
    for _ in range(n):
        phi = np.array([1.0, rng.standard_normal()])
        est.update(phi, float(phi @ truth) + true_noise * rng.standard_normal())
    return est


def test_the_noise_is_the_datas_and_the_declared_one_only_its_prior() -> None:
    """Declared at 0.01 against a residual of 0.3 (a model that is not the object, in this
    regression's terms), the estimator takes the 0.3 from the data: its change detector reads
    no change in a stationary run, and its standard deviations cover its errors as they do when
    the noise is declared right."""
    from mmtele.estimation.info_rls import ir_sigma2

    errs, stds, stds_right = [], [], []
    for seed in range(12):
        est = _stationary_run(seed, declared=0.01, true_noise=0.3)
        assert est.resets == 0
        assert np.sqrt(ir_sigma2(est.st, est.cfg)) == pytest.approx(0.3, rel=0.06)
        errs.append(est.theta[0] - 5.0)
        stds.append(np.sqrt(est.variance[0]))
        stds_right.append(np.sqrt(_stationary_run(seed, 0.3, 0.3).variance[0]))
    assert np.mean(stds) == pytest.approx(np.mean(stds_right), rel=0.05)
    assert np.std(errs) < 1.5 * np.mean(stds)  # they cover the spread over seeds


def test_a_storm_of_resets_disarms_the_detector_instead() -> None:
    """An object that the model cannot follow (its truth jumps every 0.3 s): at most two resets
    in any 10 s, the rest counted as storms, and the detector waits for a fit."""
    from mmtele.estimation.info_rls import ALARM_STORMS, STORM_SAMPLES

    rng = np.random.default_rng(5)
    est = InformationRLS([0.0, 0.0], P0=1e2, lam=0.999, sigma=0.01, tol=np.inf,
                         reset_threshold=100.0)
    resets_at = []
    for k in range(40_000):
        truth = np.array([5.0, -3.0]) if (k // 300) % 2 == 0 else np.array([9.0, 2.0])
        if k < 3000:
            truth = np.array([5.0, -3.0])  # settled first, so the detector arms
        phi = np.array([1.0, rng.standard_normal()])
        before = est.resets
        est.update(phi, float(phi @ truth) + 0.01 * rng.standard_normal())
        if est.resets != before:
            resets_at.append(k)
    assert resets_at, "the first change must still be seen"
    for i in range(len(resets_at) - 2):
        assert resets_at[i + 2] - resets_at[i] >= STORM_SAMPLES, resets_at
    assert est.st.alarm[ALARM_STORMS] >= 1


def test_an_estimate_held_at_its_bound_is_never_flagged() -> None:
    """The bound, not the data, decides a parameter pinned at it: however much information the
    window holds, it is not reported identifiable."""
    rng = np.random.default_rng(2)
    est = InformationRLS([1.0, 0.0], P0=1e2, lam=1.0, sigma=0.01, tol=0.05,
                         lo=[0.5, -10.0], hi=[2.5, 10.0])
    for _ in range(2000):
        phi = np.array([1.0, rng.standard_normal()])
        est.update(phi, float(phi @ np.array([0.3, 1.0])) + 0.01 * rng.standard_normal())
    assert est.theta[0] == pytest.approx(0.5)
    assert est.flags.tolist() == [0, 1]
