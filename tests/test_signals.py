"""Streaming filters against scipy.signal.sosfilt; the differentiator."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import signal

from blocks import Differentiator, LowPass
from mmtele.errors import ScenarioError
from mmtele.signals import design_lowpass, sos_bank_init, sos_bank_step


@pytest.mark.parametrize("order", [1, 2, 3, 4, 7])
def test_streaming_filter_equals_sosfilt(order: int) -> None:
    rng = np.random.default_rng(7)
    x = rng.standard_normal((3, 4000)).cumsum(axis=1)
    sos = design_lowpass(10.0, 1000.0, order)
    z = np.zeros((3, sos.shape[0], 2))
    y = np.empty_like(x)
    out = np.empty(3)
    for k in range(x.shape[1]):
        sos_bank_step(sos, z, x[:, k].copy(), out)
        y[:, k] = out
    ref = signal.sosfilt(sos, x, axis=1)
    np.testing.assert_allclose(y, ref, rtol=1e-12, atol=1e-12)


def test_streaming_filter_from_rest_equals_sosfilt_with_zi() -> None:
    rng = np.random.default_rng(8)
    x = 5.0 + 0.1 * rng.standard_normal(2000)
    sos = design_lowpass(10.0, 1000.0, 2)
    z = sos_bank_init(sos, np.array([x[0]]))
    out = np.empty(1)
    y = np.empty_like(x)
    for k in range(x.size):
        sos_bank_step(sos, z, x[k:k + 1].copy(), out)
        y[k] = out[0]
    ref, _ = signal.sosfilt(sos, x, zi=signal.sosfilt_zi(sos) * x[0])
    np.testing.assert_allclose(y, ref, rtol=1e-12, atol=1e-12)


def test_lowpass_object_matches_and_attenuates() -> None:
    lp = LowPass(10.0, 1000.0, order=2)
    t = np.arange(5000) * 1e-3
    x = np.sin(2 * np.pi * 100.0 * t)  # a decade above the cut-off: -40 dB for order 2
    y = np.array([lp.step(v)[0] for v in x])
    np.testing.assert_allclose(y, signal.sosfilt(lp.sos, x), rtol=1e-12, atol=1e-12)
    assert np.max(np.abs(y[2000:])) < 0.012


def test_cutoff_above_nyquist_is_rejected() -> None:
    with pytest.raises(ScenarioError, match="below Nyquist"):
        design_lowpass(600.0, 1000.0)
    with pytest.raises(ScenarioError, match="order"):
        design_lowpass(10.0, 1000.0, 0)


def test_differentiator_of_a_ramp_and_a_sine() -> None:
    d = Differentiator(1e-3)
    assert d.step(2.0)[0] == 0.0  # the first sample starts the state
    for k in range(1, 10):
        assert d.step(2.0 + 0.5 * k * 1e-3)[0] == pytest.approx(0.5, rel=1e-9)
    d = Differentiator(1e-4)
    t = np.arange(2000) * 1e-4
    y = np.array([d.step(np.sin(2 * np.pi * t_k))[0] for t_k in t])
    # backward difference = derivative at the half step, to O(h^2)
    np.testing.assert_allclose(y[1:], 2 * np.pi * np.cos(2 * np.pi * (t[1:] - 0.5e-4)), atol=1e-5)
