"""One mass with bias from three axes: recovery, rest without drift, bad samples, health."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mmtele.estimation.inertial import mass_bias_predict, mass_bias_state, mass_bias_step
from mmtele.estimation.info_rls import IRConfig

G = np.array([0.0, 0.0, -9.81])


def test_recovers_mass_and_bias_from_exciting_noise_free_data() -> None:
    st = mass_bias_state(0.5, sigma=0.03)
    cfg = IRConfig(lam=1.0, sigma2=0.03**2, tol=0.05, dead_zone=0.0)
    m, b = 0.305, np.array([0.02, -0.01, 0.05])
    for k in range(6000):
        t = k * 1e-3
        a = np.array([np.sin(3.1 * t), np.cos(3.1 * t), 0.0])
        assert mass_bias_step(st, cfg, a, m * (a - G) + b, G) == 3
    theta = st.theta_s * st.s
    assert theta[0] == pytest.approx(m, rel=1e-6)
    np.testing.assert_allclose(theta[1:], b, atol=1e-5)  # b_z: the prior still weighs 2e-6
    out = np.zeros(3)
    mass_bias_predict(st, np.zeros(3), G, out)
    np.testing.assert_allclose(out, m * -G + b, rtol=1e-6)
    assert st.flags.tolist() == [1, 1, 1, 1]


def test_at_rest_mass_and_vertical_bias_are_flagged_and_held() -> None:
    rng = np.random.default_rng(8)
    st = mass_bias_state(0.5, sigma=0.03)
    cfg = IRConfig(lam=0.9998, sigma2=0.03**2, tol=0.05, dead_zone=0.0)
    m, b = 0.305, np.array([0.02, -0.01, 0.05])
    for k in range(5000):  # 5 s of motion, then rest
        a = 0.5 * np.array([np.sin(3.1e-3 * k), np.cos(3.1e-3 * k), 0.0])
        F = m * (a - G) + b + 0.03 * rng.standard_normal(3)
        mass_bias_step(st, cfg, a + 2e-3 * rng.standard_normal(3), F, G, 0.01)
    assert st.theta_s[0] * st.s[0] == pytest.approx(m, rel=0.01)
    m_track = []
    for _ in range(60_000):  # one minute at rest, noisy sensors
        a = 2e-3 * rng.standard_normal(3)
        F = m * (np.zeros(3) - G) + b + 0.03 * rng.standard_normal(3)
        mass_bias_step(st, cfg, a, F, G, 0.01)
        m_track.append(st.theta_s[0] * st.s[0])
    m_track_arr = np.array(m_track)
    assert (m_track_arr.max() - m_track_arr.min()) / 0.305 < 0.005  # < 0.5 % over 60 s
    assert st.flags[0] == 0 and st.flags[3] == 0  # m and b_z: not separately identifiable
    assert st.flags[1] == 1 and st.flags[2] == 1  # horizontal biases are


def test_bad_axes_are_skipped_and_counted() -> None:
    st = mass_bias_state(0.305, sigma=0.03)
    cfg = IRConfig(lam=1.0, sigma2=0.03**2, tol=0.05, dead_zone=0.0)
    before = (st.theta_s.copy(), st.R.copy())
    assert mass_bias_step(st, cfg, np.array([math.nan, 0.0, 0.0]),
                          np.array([0.0, math.inf, math.nan]), G) == 0
    assert st.counts[1] == 3
    np.testing.assert_array_equal(st.theta_s, before[0])
    np.testing.assert_array_equal(st.R, before[1])


def test_a_mass_that_the_motion_pulls_faster_than_its_deviation_is_not_flagged() -> None:
    # the information says the mass is known (bit 0 set every tick); the watch clears the bit
    # while the mass moves away from its own 5 s average by more than two deviations and half
    # a percent, and sets it again once it stays
    from mmtele.estimation.inertial import MW_SIZE, mass_settled_flags

    lam, std, m0 = 0.9998, 0.001, 0.305
    mw = np.zeros(MW_SIZE)
    flags = [mass_settled_flags(mw, lam, m0, std, 1, 0) for _ in range(5000)]
    assert flags[0] == 0 and flags[-1] == 1  # once the watch has an average: settled
    # a motion onset pulls the mass 2 % down within a second (as on a MuJoCo block under 0.1 N
    # of wrist noise, its deviation 0.3 %): not flagged while it moves
    pulled = [mass_settled_flags(mw, lam, m0 * (1 - 0.02 * min(1.0, k / 1000)), std, 1, 0)
              for k in range(1000)]
    assert pulled[0] == 1 and pulled[-1] == 0
    # held there, it settles again when its average has caught up
    held = [mass_settled_flags(mw, lam, 0.98 * m0, std, 1, 0) for _ in range(20000)]
    assert held[0] == 0 and held[-1] == 1
    # the bias bits are the information's alone
    assert mass_settled_flags(mw, lam, 0.9 * m0, std, 0b1111, 0) == 0b1110
    # a reset starts the average afresh: not flagged until it has filled again
    assert mass_settled_flags(mw, lam, 0.9 * m0, std, 1, 1) == 0
