"""Link-loss fade and passivity observer."""

from __future__ import annotations

import numpy as np
import pytest

from mmtele.operator.safety import fade_step, po_step, smooth_gain


def test_passivity_observer_against_a_hand_computed_energy() -> None:
    # a 2 kg mass on a 300 N/m spring released from 1 cm: the spring port gives back exactly the
    # energy it stored, 0.5 k x0^2 = 15 mJ, by the time the mass passes x = 0
    k, m, h = 300.0, 2.0, 1e-5
    x, v = 0.01, 0.0
    energy = np.zeros(1)
    t_quarter = 0.5 * np.pi * np.sqrt(m / k)
    for _ in range(int(round(t_quarter / h))):
        f = -k * x
        v_mid = v + 0.5 * h * f / m
        po_step(energy, 0, np.array([f]), np.array([v_mid]), h)
        v += h * f / m
        x += h * v
    assert energy[0] == pytest.approx(0.5 * k * 0.01**2, rel=1e-3)


def test_passivity_observer_of_a_damper_only_absorbs() -> None:
    rng = np.random.default_rng(0)
    energy = np.zeros(1)
    for _ in range(1000):
        v = rng.standard_normal(3)
        po_step(energy, 0, -5.0 * v, v, 1e-3)  # f = -b v: the port takes energy, never gives
    assert energy[0] < 0.0
    assert np.all(np.diff([smooth_gain(a) for a in np.linspace(0, 1, 101)]) >= 0.0)


def test_fade_out_and_in_is_smooth_and_complete() -> None:
    alpha = np.ones(1)
    h, gains = 1e-3, []
    for k in range(3000):  # healthy 0.5 s, lost 2 s, healthy again
        age = 0.05 if (k < 500 or k >= 2500) else 0.05 + (k - 500) * h
        gains.append(fade_step(alpha, age, 0.25, 0.5, h))
    g = np.array(gains)
    assert g[:500].min() == 1.0
    assert g[1300:2500].max() == 0.0  # fully faded within timeout + fade_time
    assert g[-1] == 1.0  # back
    assert np.max(np.abs(np.diff(g))) < 2.0 * h / 0.5 * 1.875  # no jump: slope of s <= 1.875
    with np.errstate(all="raise"):
        assert fade_step(np.zeros(1), float("nan"), 0.25, 0.5, h) == 0.0
