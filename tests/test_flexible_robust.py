"""The robust flexible estimators: recovery, identifiability under a held grip, bad samples,
numerical health."""

from __future__ import annotations

import math

import numpy as np
import pytest

from blocks import onset_step, width_from_onset
from mmtele.estimation.flexible_robust import (
    FLEX_DOUBLE_STAGE,
    FLEX_GAUSS_NEWTON,
    FLEX_KELVIN_VOIGT,
    WW_SIZE,
    flexible_states,
    robust_flexible_physical,
    robust_flexible_predict,
    robust_flexible_step,
    settled_flags,
)
from mmtele.estimation.info_rls import IRConfig
from mmtele.models import hc_force, kv_force

K, B, N = 8.0e4, 2.4e4, 1.5


def _states(method: int, theta0: list[float], sigma: float = 0.01, P0: float = 100.0,  # type: ignore[no-untyped-def]
            lam: float = 0.999):
    w0 = theta0[3] if len(theta0) == 4 else None
    st1, st2 = flexible_states(method, theta0[0], theta0[1], theta0[2], sigma, P0, w0=w0)
    cfg1 = IRConfig(lam=lam, sigma2=sigma**2, tol=0.05, dead_zone=0.0, step_max=0.25)
    cfg2 = IRConfig(lam=lam, sigma2=(sigma / 10.0) ** 2, tol=0.05, dead_zone=0.0, step_max=0.25)
    return st1, st2, cfg1, cfg2


def _squeeze(n: int = 20000):  # type: ignore[no-untyped-def]
    t = np.arange(n) * 1e-3
    x = 0.003 + 0.0015 * np.sin(2 * np.pi * 0.5 * t)
    xdot = 0.0015 * np.pi * np.cos(2 * np.pi * 0.5 * t)
    return x, xdot


@pytest.mark.parametrize("method", [FLEX_GAUSS_NEWTON, FLEX_DOUBLE_STAGE])
def test_hunt_crossley_methods_recover_parameters_from_noise_free_squeeze(method: int) -> None:
    st1, st2, cfg1, cfg2 = _states(method, [5e4, 1e4, 1.3])
    x, xdot = _squeeze()
    for xk, vk in zip(x, xdot, strict=True):
        assert robust_flexible_step(method, st1, st2, cfg1, cfg2, xk, vk,
                                    hc_force(xk, vk, K, B, N))
    K_hat, B_hat, n_hat = robust_flexible_physical(method, st1, st2)
    assert K_hat == pytest.approx(K, rel=1e-4)
    assert n_hat == pytest.approx(N, rel=1e-5)
    assert B_hat == pytest.approx(B, rel=1e-2)
    assert robust_flexible_predict(method, st1, st2, 0.004, 0.0) == pytest.approx(
        hc_force(0.004, 0.0, K, B, N), rel=1e-3)


def test_gauss_newton_from_the_thesis_guess() -> None:
    st1, st2, cfg1, cfg2 = _states(FLEX_GAUSS_NEWTON, [50.0, 5.0, 1.3], P0=1e4)
    x, xdot = _squeeze()
    for xk, vk in zip(x, xdot, strict=True):
        robust_flexible_step(FLEX_GAUSS_NEWTON, st1, st2, cfg1, cfg2, xk, vk,
                             hc_force(xk, vk, K, B, N))
    K_hat, _, n_hat = robust_flexible_physical(FLEX_GAUSS_NEWTON, st1, st2)
    assert K_hat == pytest.approx(K, rel=1e-3) and n_hat == pytest.approx(N, rel=1e-3)


def test_gauss_newton_refines_the_width() -> None:
    w0 = 0.060
    st1, st2, cfg1, cfg2 = _states(FLEX_GAUSS_NEWTON, [7e4, 2e4, 1.4, 0.0605], P0=100.0)
    x, xdot = _squeeze()
    w = w0 - 2 * x
    for wk, vk in zip(w, xdot, strict=True):
        x_est = 0.5 * (st1.theta_s[3] * st1.s[3] - wk)
        robust_flexible_step(FLEX_GAUSS_NEWTON, st1, st2, cfg1, cfg2, x_est, vk,
                             hc_force(0.5 * (w0 - wk), vk, K, B, N))
    assert st1.theta_s[3] * st1.s[3] == pytest.approx(w0, abs=2e-5)


def test_kelvin_voigt_recovers_linear_contact() -> None:
    st1, st2, cfg1, cfg2 = _states(FLEX_KELVIN_VOIGT, [1e3, 1.0, 1.0])
    x, xdot = _squeeze()
    for xk, vk in zip(x, xdot, strict=True):
        robust_flexible_step(FLEX_KELVIN_VOIGT, st1, st2, cfg1, cfg2, xk, vk,
                             kv_force(xk, vk, 4e3, 30.0))
    k_hat, b_hat, n_hat = robust_flexible_physical(FLEX_KELVIN_VOIGT, st1, st2)
    assert (k_hat, b_hat, n_hat) == pytest.approx((4e3, 30.0, 1.0), rel=1e-6)


@pytest.mark.parametrize("method", [FLEX_GAUSS_NEWTON, FLEX_DOUBLE_STAGE])
def test_held_grip_flags_and_holds_K_and_n_while_fitting_the_force(method: int) -> None:
    rng = np.random.default_rng(11)
    st1, st2, cfg1, cfg2 = _states(method, [5e4, 1e4, 1.3], lam=0.9998)
    F_true = hc_force(0.003, 0.0, K, B, N)
    track = []
    for k in range(80_000):
        xk = 0.003 + 2e-7 * rng.standard_normal()  # held: noise only
        vk = 1e-5 * rng.standard_normal()
        robust_flexible_step(method, st1, st2, cfg1, cfg2, xk, vk,
                             F_true + 0.01 * rng.standard_normal())
        if k >= 20_000:
            track.append(robust_flexible_physical(method, st1, st2))
    assert robust_flexible_predict(method, st1, st2, 0.003, 0.0) == pytest.approx(F_true,
                                                                                  rel=0.01)
    track_arr = np.array(track)
    drift = (track_arr.max(axis=0) - track_arr.min(axis=0)) / np.abs(track_arr.mean(axis=0))
    assert drift[0] < 0.05 and drift[2] < 0.05  # K and n: no wandering over 60 s
    if method == FLEX_GAUSS_NEWTON:
        assert st1.flags[0] == 0 and st1.flags[2] == 0  # flagged: not separately identifiable


@pytest.mark.parametrize("method", [FLEX_GAUSS_NEWTON, FLEX_DOUBLE_STAGE, FLEX_KELVIN_VOIGT])
def test_bad_samples_are_skipped_and_leave_the_state_unchanged(method: int) -> None:
    st1, st2, cfg1, cfg2 = _states(method, [5e4, 1e4, 1.3])
    before = [a.copy() for a in (st1.theta_s, st1.R, st2.theta_s, st2.R)]
    for x, xdot, F in [(math.nan, 0.0, 5.0), (0.003, math.inf, 5.0), (0.003, 0.0, math.nan),
                       (-1e-3, 0.0, 5.0), (0.0, 0.0, 0.0)]:
        assert not robust_flexible_step(method, st1, st2, cfg1, cfg2, x, xdot, F)
    assert st1.counts[1] == 5
    for a, b in zip(before, (st1.theta_s, st1.R, st2.theta_s, st2.R), strict=True):
        np.testing.assert_array_equal(a, b)


def test_contact_onset_gives_the_width() -> None:
    state = np.zeros(2)
    w = np.linspace(0.070, 0.055, 1501)
    F = np.array([hc_force(0.5 * (0.060 - wk), 0.0, K, B, N) for wk in w])
    hits = [k for k in range(w.size) if onset_step(state, w[k], F[k], 0.2)]
    assert len(hits) == 1
    w0 = width_from_onset(state[1], 0.2, K, N)
    assert w0 == pytest.approx(0.060, abs=2e-5)  # to the width sampling, 10 um


def test_gauss_newton_stays_healthy_over_two_million_updates() -> None:
    from numba import njit

    from mmtele.estimation.flexible_robust import robust_flexible_step as step

    @njit(cache=False)
    def run(n, st1, st2, c1, c2):  # type: ignore[no-untyped-def]
        seed = 7
        for k in range(n):
            seed = (1103515245 * seed + 12345) % 2147483648
            u = seed / 2147483648.0 - 0.5
            x = 0.003 + 0.0015 * math.sin(2 * math.pi * 0.25e-3 * k)
            xd = 0.0015 * 2 * math.pi * 0.25 * math.cos(2 * math.pi * 0.25e-3 * k)
            F = 8e4 * x**1.5 * (1.0 + 0.3 * xd) + 0.02 * u
            step(FLEX_GAUSS_NEWTON, st1, st2, c1, c2, x, xd, F)

    st1, st2, cfg1, cfg2 = _states(FLEX_GAUSS_NEWTON, [50.0, 5.0, 1.3], lam=0.9998)
    run(2_000_000, st1, st2, cfg1, cfg2)
    np.testing.assert_array_equal(st1.R, st1.R.T)
    assert np.linalg.eigvalsh(st1.R).min() > 0.0
    K_hat, _, n_hat = robust_flexible_physical(FLEX_GAUSS_NEWTON, st1, st2)
    assert K_hat == pytest.approx(K, rel=1e-3) and n_hat == pytest.approx(N, rel=1e-3)


@pytest.mark.parametrize("guess", ["52 mm", "61 mm"])
def test_the_width_online_stays_in_contact_and_flags_only_what_it_knows(guess: str) -> None:
    """The three failures an estimated width can have, each checked tick by tick on the thesis
    protocol with the grip squeezed (true width 60 mm, grip 54 mm): from a guess below the grip
    (52 mm) every sample would lie outside the model's domain (no penetration) and the estimate
    could never correct itself; it is raised to the grip while the finger force says contact.
    The width is never flagged identifiable with an error its standard deviation does not cover,
    nor are K and n while the grip is held (one combination of the three is known then)."""
    from mmtele.record import Col
    from mmtele.scenario import load_scenario
    from mmtele.simulation import build

    sc = load_scenario("paper-squeeze", [
        "duration=30", "estimation.beside=null", "estimation.flexible.method=gauss_newton",
        "estimation.flexible.refine_width=true", f"estimation.flexible.width={guess}"])
    r = build(sc).run().record
    t, w0, sd = r[:, Col.T], r[:, Col.W0_HAT], r[:, Col.W0_STD_HAT]
    contact = r[:, Col.F1_MEAS] > 0.5
    assert not np.any(contact & (w0 <= r[:, Col.W_FILT]))  # never below the grip in contact
    assert np.all(r[contact, Col.X_FILT] > 0.0)  # every sample in the model's domain
    err = w0 - sc.object.width
    # the squeeze moves it toward the width; with n free down to 0.5 the three settle slowly
    # along their ridge (at 30 s: 2.8 mm off from 52 mm, 0.57 mm from 61 mm; with n from 1,
    # within 0.1 mm): docs/mujoco.md, "The width online"
    assert abs(err[-1]) < abs(float(guess.split()[0]) * 1e-3 - sc.object.width)
    flags = r[:, Col.FLEX_FLAGS_HAT].astype(int)
    w0_flagged = (flags >> 3) & 1 == 1
    assert not np.any(w0_flagged & (np.abs(err) > 2.0 * sd))
    held = t < 5.0  # before the squeeze starts
    assert not np.any(held & ((flags & 0b1101) != 0))


def test_the_width_stays_where_it_is_while_the_grip_is_held() -> None:
    """A held grip determines one combination of K, n and w0, not the width: from a guess 1 mm
    off the width stays exactly at its guess, unflagged, while K and n fit the force along the
    ridge; the grip squeezed from 10 s, it moves."""
    from mmtele.record import Col
    from mmtele.scenario import load_scenario
    from mmtele.simulation import build

    sc = load_scenario("paper-squeeze", [
        "duration=14", "estimation.beside=null", "estimation.flexible.method=gauss_newton",
        "estimation.flexible.refine_width=true", "estimation.flexible.width=61 mm",
        "operator.grip=[{start: 10 s, duration: 4 s, frequency: 0.25 Hz, amplitude: 3 mm, "
        "ramp: 1 s}]"])
    r = build(sc).run().record
    t, w0 = r[:, Col.T], r[:, Col.W0_HAT]
    held = t < 10.0
    assert np.all(w0[held] == 0.061)
    assert not np.any((r[held, Col.FLEX_FLAGS_HAT].astype(int) >> 3) & 1)
    assert abs(w0[-1] - 0.061) > 1e-5  # squeezed, the data move it


def _watch(theta_of_tick: list[tuple[float, float, float]], std: float) -> list[int]:
    """The known-width flags, all three bits set by the information rule, of an estimate that
    goes through ``theta_of_tick`` with the relative standard deviation ``std``."""
    ww = np.zeros(WW_SIZE)
    s = np.full(3, std)
    return [settled_flags(ww, 0.9998, np.array(th), s, 0b111) for th in theta_of_tick]


def test_a_settled_estimate_keeps_its_flags_and_a_drifting_one_loses_them() -> None:
    rng = np.random.default_rng(3)
    steady = [(math.log(8e4) + 0.001 * z, 1.5 + 0.001 * z, 0.05) for z in rng.normal(size=20000)]
    flags = _watch(steady, 0.002)  # scattered within half its standard deviation
    assert all(f == 0 for f in flags[:500])  # no average yet over the first 0.5 s
    assert np.mean([f == 0b111 for f in flags[1000:]]) > 0.95
    # K sliding along the ridge by 2 % a second (a block creeping under a held grip), n with it
    drift = [(math.log(8e4) + 2e-5 * k, 1.5 - 3e-5 * k, 0.05) for k in range(20000)]
    flags = _watch(drift, 0.002)
    assert all(f == 0 for f in flags[2000:])  # K and n not settled, and B = (B/K) K with K
    drift_n = [(math.log(8e4), 1.5 - 3e-5 * k, 0.05) for k in range(20000)]
    assert all(f == 0b011 for f in _watch(drift_n, 0.002)[2000:])  # n alone moves
