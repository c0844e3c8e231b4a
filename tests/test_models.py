"""Contact and inertial models: closed forms, the no-pull property, finite-difference Jacobians."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mmtele.estimation.flexible_robust import gn_model
from mmtele.models import (
    CONTACT_HUNT_CROSSLEY,
    CONTACT_KELVIN_VOIGT,
    contact_force,
    contact_forces,
    contact_jacobians,
    hc_force,
    hc_potential,
    inertial_force,
    inertial_jacobian,
    kv_force,
)

finite = st.floats(-1.0, 1.0, allow_nan=False)
positive = st.floats(1e-3, 1e6, allow_nan=False)


def test_hunt_crossley_closed_form() -> None:
    # 8e4 * 0.003^1.5 = 13.145 N at rest: the design's "about 13 N per finger at 3 mm"
    assert hc_force(0.003, 0.0, 8.0e4, 2.4e4, 1.5) == pytest.approx(8.0e4 * 0.003**1.5, rel=1e-14)
    assert hc_force(0.003, 0.0, 8.0e4, 2.4e4, 1.5) == pytest.approx(13.145, abs=1e-3)
    x, xd = 0.002, 0.01
    assert hc_force(x, xd, 5e4, 1e4, 1.3) == pytest.approx(5e4 * x**1.3 + 1e4 * x**1.3 * xd)


def test_no_contact_no_force() -> None:
    assert hc_force(0.0, 1.0, 8e4, 2.4e4, 1.5) == 0.0
    assert hc_force(-0.001, -1.0, 8e4, 2.4e4, 1.5) == 0.0
    assert kv_force(-0.001, 5.0, 1e3, 10.0) == 0.0


@settings(max_examples=300, deadline=None)
@given(x=st.floats(-0.01, 0.02), xdot=st.floats(-10.0, 10.0), K=positive,
       B=st.floats(0.0, 1e6), n=st.floats(1.0, 2.5))
def test_hunt_crossley_never_pulls(x: float, xdot: float, K: float, B: float, n: float) -> None:
    assert hc_force(x, xdot, K, B, n) >= 0.0


@settings(max_examples=300, deadline=None)
@given(x=st.floats(-0.01, 0.02), xdot=st.floats(-10.0, 10.0), k=positive, b=st.floats(0.0, 1e5))
def test_kelvin_voigt_never_pulls(x: float, xdot: float, k: float, b: float) -> None:
    assert kv_force(x, xdot, k, b) >= 0.0


@pytest.mark.parametrize("model", [CONTACT_HUNT_CROSSLEY, CONTACT_KELVIN_VOIGT])
def test_the_crlb_jacobian_finite_difference(model: int) -> None:
    """``contact_jacobians`` is what the Cramer-Rao bound of the flexible model is built on."""
    x = np.array([0.003, 0.002, 0.004, -0.001, 0.0025])
    xdot = np.array([0.0, 0.02, -0.01, 0.01, -5.0])  # the last: a release that clips the force
    theta = np.array([8.0e4, 2.4e4, 1.5])
    J = contact_jacobians(model, x, xdot, *theta)
    for i in range(3):
        h = 1e-6 * theta[i]
        up, dn = theta.copy(), theta.copy()
        up[i] += h
        dn[i] -= h
        numeric = (contact_forces(model, x, xdot, *up) - contact_forces(model, x, xdot, *dn)) / (
            2 * h)
        np.testing.assert_allclose(J[:, i], numeric, rtol=1e-6, atol=1e-9, err_msg=str(i))
    assert (J[3] == 0.0).all() and (J[4] == 0.0).all()  # no contact, clipped release
    for k in range(x.size):  # the arrays agree with the scalar dispatch
        assert contact_forces(model, x, xdot, *theta)[k] == contact_force(model, x[k], xdot[k],
                                                                          *theta)


@pytest.mark.parametrize(("width", "xdot"), [(False, 0.0), (False, 0.02), (True, -0.01),
                                             (True, 0.03)])
def test_the_gauss_newton_jacobian_finite_difference(width: bool, xdot: float) -> None:
    """The regressor the Gauss-Newton update uses is the model's derivative in its scaled
    parameters ``[ln K, B/K, n(, w0)]``, the width through ``x = (w0 - w) / 2``."""
    w = 0.054
    s = np.array([1.0, 1.0, 1.0, 0.01] if width else [1.0, 1.0, 1.0])
    theta = np.array([math.log(8.0e4), 0.3, 1.5, 0.06][:s.size]) / s

    def f(th: np.ndarray) -> float:
        w0 = th[3] * s[3] if width else 0.06
        return gn_model(th, s, 0.5 * (w0 - w), xdot, np.empty(s.size))

    phi = np.empty(s.size)
    F = gn_model(theta, s, 0.003, xdot, phi)
    assert F == pytest.approx(hc_force(0.003, xdot, 8.0e4, 0.3 * 8.0e4, 1.5), rel=1e-12)
    for i in range(s.size):
        h = 1e-6
        up, dn = theta.copy(), theta.copy()
        up[i] += h
        dn[i] -= h
        assert phi[i] == pytest.approx((f(up) - f(dn)) / (2 * h), rel=1e-6), i


def test_potential_is_the_integral_of_the_elastic_force() -> None:
    K, n = 8.0e4, 1.5
    xs = np.linspace(0.0, 0.003, 20001)
    work = np.trapezoid([hc_force(x, 0.0, K, 0.0, n) for x in xs], xs)
    assert hc_potential(0.003, K, n) == pytest.approx(work, rel=1e-7)


def test_inertial_model_holds_the_weight_at_rest() -> None:
    F = inertial_force(0.305, np.zeros(3))
    np.testing.assert_allclose(F, [0.0, 0.0, 0.305 * 9.81], rtol=1e-15)
    a = np.array([1.0, -2.0, 0.5])
    np.testing.assert_allclose(inertial_force(2.0, a), 2.0 * (a - [0, 0, -9.81]))
    np.testing.assert_allclose(inertial_jacobian(a), a - np.array([0, 0, -9.81]))
    assert math.isclose(float(np.linalg.norm(inertial_force(1.0, [0, 0, -9.81]))), 0.0)


def test_operator_script_derivatives_are_consistent_and_smooth() -> None:
    from mmtele.physics.script import GripSegment, MotionSegment, script_operator

    h = 1e-3
    tr = script_operator(10.0, h, np.array([0.4, 0.0, 0.3]),
                         [MotionSegment(1.0, 6.0, 0.5, (0.07, 0.05), (0.0, 1.5708), 1.0)],
                         0.054, [GripSegment(2.0, 5.0, 0.25, 0.003, 1.0)])
    # velocity and acceleration are the derivatives of position (central differences)
    np.testing.assert_allclose(np.gradient(tr.p[:, 1], h)[1:-1], tr.v[1:-1, 1], atol=2e-5)
    np.testing.assert_allclose(np.gradient(tr.v[:, 1], h)[1:-1], tr.a[1:-1, 1], atol=1e-3)
    np.testing.assert_allclose(np.gradient(tr.w, h)[1:-1], tr.wdot[1:-1], atol=2e-6)
    # no acceleration step anywhere, the ramps' ends included
    assert np.max(np.abs(np.diff(tr.a[:, :2], axis=0))) < 0.01
