"""A contact that relaxes: a Hunt-Crossley (or Kelvin-Voigt) elastic branch in parallel with
relaxing Maxwell branches, the generalized Maxwell (Wiechert 1893) solid.

Each finger presses the object with::

    F = max(0, F_e(x, xdot) + sum_i q_i)      for x > 0,   F = 0 otherwise

where ``F_e`` is the elastic branch of :mod:`mmtele.models.contact` before its clip (Hunt-Crossley
``K x^n + B x^n xdot``, or Kelvin-Voigt ``k x + b xdot``), and each Maxwell branch ``i`` (a spring
of stiffness ``k_i`` [N/m] in series with a dashpot of time constant ``tau_i = c_i / k_i`` [s])
carries the force ``q_i`` [N]::

    dq_i/dt = k_i xdot - q_i / tau_i

A penetration step ``dx`` held from ``t = 0`` thus gives ``q_i(t) = k_i dx exp(-t / tau_i)``: the
force jumps by ``sum k_i dx`` and relaxes toward the elastic branch's. With one branch and a linear
elastic branch this is the standard linear solid (Zener 1948). The form is that of linear
viscoelasticity's Prony series (Tschoegl 1989, *The Phenomenological Theory of Linear Viscoelastic
Behavior*, ch. 3), here added to the nonlinear elastic contact instead of scaling it as Fung's
quasi-linear viscoelasticity does (Fung 1993, *Biomechanics*, sec. 7.6): with the branches linear,
the force is linear in every ``k_i`` once the ``tau_i`` are known, which keeps the estimator
(:mod:`mmtele.estimation.relaxing`) a small Gauss-Newton problem.

**Out of contact** (``x <= 0``) a branch is not driven and its force decays, ``dq_i/dt = -q_i /
tau_i``: the material recovers with its own time constant while the finger is away. A fast release
makes the branch's force negative (the surface lags behind the finger); the total is clipped at
zero, a finger never pulls.

**Discrete step.** The branch is advanced exactly over a step ``h`` with the rate held
(zero-order hold), so the update is stable for any ``tau_i > 0``::

    q_i <- a_i q_i + k_i tau_i (1 - a_i) xdot,      a_i = exp(-h / tau_i)

**Energy.** A branch stores ``q_i^2 / (2 k_i)`` in its spring and dissipates ``q_i^2 / c_i >= 0``
in its dashpot, so the relaxing contact is passive whenever its elastic branch is.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

from mmtele.models.contact import CONTACT_KELVIN_VOIGT

MAX_BRANCHES = 2
"""Relaxing branches the plant carries per finger."""
TAU_GRID: NDArray[np.float64] = 0.2 * 2.0 ** (0.5 * np.arange(13, dtype=np.float64))  # N_GRID
"""The time constants [s] on which a branch's strain is kept when its own time constant is
still being estimated: 0.2 to 12.8 s, a factor of the square root of two apart (users' soft
materials relax over 0.2-10 s). The robot side's estimator runs one member on each
(:mod:`mmtele.estimation.relaxing`) and the operator side one strain on each, so that a strain
at the estimate of the moment is there by interpolation, whatever the estimate was when the
penetration moved (:func:`strain_at`)."""
N_GRID = 13
DLN_TAU = 0.5 * math.log(2.0)
"""The grid's step in ``ln tau``."""


@njit(cache=True)
def elastic_force_unclipped(model: int, x: float, xdot: float, K: float, B: float,
                            n: float) -> float:
    """The elastic branch's force [N] before the contact's clip: Hunt-Crossley
    ``K x^n + B x^n xdot``, or Kelvin-Voigt ``K x + B xdot``; 0 out of contact (``x <= 0``)."""
    if x <= 0.0:
        return 0.0
    if model == CONTACT_KELVIN_VOIGT:
        return K * x + B * xdot  # k x + b xdot
    xn = x**n
    return K * xn + B * xn * xdot  # K x^n + B x^n xdot


@njit(cache=True)
def relaxing_force(model: int, x: float, xdot: float, K: float, B: float, n: float,
                   q_sum: float) -> float:
    """The relaxing contact's force [N]: ``max(0, F_e + q_sum)`` in contact (``x > 0``), 0
    out of it, for the branches' summed force ``q_sum`` [N]."""
    if x <= 0.0:
        return 0.0
    f = elastic_force_unclipped(model, x, xdot, K, B, n) + q_sum  # F_e + sum q_i
    return f if f > 0.0 else 0.0


@njit(cache=True)
def branch_decay(h: float, tau: float) -> float:
    """A branch's decay over a step: ``exp(-h / tau)`` for step ``h`` [s], time constant ``tau``
    [s] (1 for ``tau = inf``)."""
    return math.exp(-h / tau)


@njit(cache=True)
def branch_step(q: float, x: float, xdot: float, k: float, tau: float, h: float) -> float:
    """A Maxwell branch's force [N] one step ``h`` [s] after ``q`` [N], at penetration ``x``
    [m] and rate ``xdot`` [m/s] (held over the step), stiffness ``k`` [N/m] and time constant
    ``tau`` [s]; out of contact it only decays."""
    if k == 0.0:
        return 0.0
    a = branch_decay(h, tau)
    if x <= 0.0:
        return a * q  # recovers, undriven
    return a * q + k * tau * (1.0 - a) * xdot  # q <- a q + k tau (1 - a) xdot


@njit(cache=True)
def branch_potential(q: float, k: float) -> float:
    """Energy [J] in a branch's spring: ``q^2 / (2 k)`` (0 for an absent branch, ``k = 0``)."""
    if k <= 0.0:
        return 0.0
    return 0.5 * q * q / k


@njit(cache=True)
def strains_step(u: NDArray[np.float64], taus: NDArray[np.float64], x: float, xdot: float,
                 h: float) -> None:
    """One step ``h`` [s] of a branch's strain [m] on each time constant of ``taus`` [s]
    (``u``, shape of ``taus``): ``u <- a u + tau (1 - a) xdot`` in contact (``x > 0`` [m]), ``a u``
    out of it, ``a = exp(-h / tau)``; a branch of stiffness ``k`` then carries ``k u``."""
    drive = math.isfinite(x) and math.isfinite(xdot) and x > 0.0
    v = xdot if drive else 0.0
    for j in range(taus.shape[0]):
        a = branch_decay(h, taus[j])
        u[j] = a * u[j] + taus[j] * (1.0 - a) * v  # u <- a u + tau (1 - a) xdot


@njit(cache=True)
def strain_at(u: NDArray[np.float64], taus: NDArray[np.float64], tau: float) -> float:
    """The strain [m] at time constant ``tau`` [s], interpolated linearly in ``ln tau`` between
    the grid's (``taus``, a factor ``exp(DLN_TAU)`` apart; clamped at its ends)."""
    f = (math.log(tau) - math.log(taus[0])) / DLN_TAU
    j = min(max(int(math.floor(f)), 0), taus.shape[0] - 2)
    w = min(max(f - j, 0.0), 1.0)
    return (1.0 - w) * u[j] + w * u[j + 1]
