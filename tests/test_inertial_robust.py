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
