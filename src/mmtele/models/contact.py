"""Contact models of a finger pressing into the object: Hunt-Crossley and Kelvin-Voigt, and the
one dispatch between them that every user calls.

Hunt-Crossley (Hunt & Crossley 1975; as used for environment estimation by Diolaiti, Melchiorri &
Stramigioli 2005 and Haddadi & Hashtrudi-Zaad 2008)::

    F = K x^n + B x^n xdot    for x > 0,   F = 0 otherwise,   and F >= 0 always

with penetration ``x`` [m], penetration rate ``xdot`` [m/s], stiffness ``K`` [N/m^n], damping
``B`` [N s/m^(n+1)] and exponent ``n`` [-]. The contact only pushes: when the damping term would
make the force negative (fast release) the force is clipped to zero, because a finger cannot pull
on a surface it is not glued to.

Kelvin-Voigt, the classic linear alternative::

    F = k x + b xdot          for x > 0,   F = 0 otherwise,   and F >= 0 always

Every function is a pure scalar function compiled with numba so that the simulator's inner loop and
the estimators call the same code as a user does from Python.

**One dispatch.** A contact model is named by an integer (:data:`CONTACT_HUNT_CROSSLEY`,
:data:`CONTACT_KELVIN_VOIGT`; :data:`CONTACT_MODELS` maps the scenario's names to them), carried in
the plant's parameters, the estimator's configuration and every parameter packet.
:func:`contact_force` and :func:`contact_potential` choose the model's function from it, and
:func:`contact_forces` / :func:`contact_jacobians` do the same over arrays.
The plant, the estimators' predictions, both renderers, the analysis and the Cramer-Rao bound call
these and nothing else, so a new model is added here once.
For Kelvin-Voigt the exponent argument is ignored (``n = 1`` by the model).
"""

from __future__ import annotations

import numpy as np
from numba import njit
from numpy.typing import NDArray

CONTACT_HUNT_CROSSLEY = 0
CONTACT_KELVIN_VOIGT = 1
CONTACT_RELAXING = 2
"""Hunt-Crossley with a relaxing branch (:mod:`mmtele.models.relaxing`): here, as a model
without its branch's state, its elastic branch alone (the force it relaxes toward)."""
CONTACT_MODELS = {"hunt_crossley": CONTACT_HUNT_CROSSLEY, "kelvin_voigt": CONTACT_KELVIN_VOIGT}
"""The scenario's names of the contact models, and the number each carries in packets."""


@njit(cache=True)
def hc_force(x: float, xdot: float, K: float, B: float, n: float) -> float:
    """Hunt-Crossley contact force [N] for penetration ``x`` [m] and rate ``xdot`` [m/s]."""
    if x <= 0.0:
        return 0.0
    xn = x**n
    f = K * xn + B * xn * xdot  # F = K x^n + B x^n xdot
    return f if f > 0.0 else 0.0


@njit(cache=True)
def hc_potential(x: float, K: float, n: float) -> float:
    """Elastic energy [J] stored in a Hunt-Crossley contact: ``K x^(n+1) / (n+1)`` for x > 0."""
    if x <= 0.0:
        return 0.0
    return K * x ** (n + 1.0) / (n + 1.0)


@njit(cache=True)
def kv_force(x: float, xdot: float, k: float, b: float) -> float:
    """Kelvin-Voigt contact force [N]: ``k x + b xdot`` for x > 0, clipped at zero."""
    if x <= 0.0:
        return 0.0
    f = k * x + b * xdot  # F = k x + b xdot
    return f if f > 0.0 else 0.0


@njit(cache=True)
def kv_potential(x: float, k: float) -> float:
    """Elastic energy [J] stored in a Kelvin-Voigt contact: ``k x^2 / 2`` for x > 0."""
    if x <= 0.0:
        return 0.0
    return 0.5 * k * x * x


@njit(cache=True)
def contact_force(model: int, x: float, xdot: float, K: float, B: float, n: float) -> float:
    """The force [N] of contact ``model`` at penetration ``x`` [m] and rate ``xdot`` [m/s]:
    Hunt-Crossley ``K x^n + B x^n xdot``, or Kelvin-Voigt ``K x + B xdot`` (``n`` unused)."""
    if model == CONTACT_KELVIN_VOIGT:
        return kv_force(x, xdot, K, B)
    return hc_force(x, xdot, K, B, n)


@njit(cache=True)
def contact_potential(model: int, x: float, K: float, n: float) -> float:
    """Elastic energy [J] stored in contact ``model`` at penetration ``x`` [m]."""
    if model == CONTACT_KELVIN_VOIGT:
        return kv_potential(x, K)
    return hc_potential(x, K, n)


@njit(cache=True)
def contact_model_of(code: float) -> int:
    """The contact model a packet's float field names; anything but Kelvin-Voigt's or the
    relaxing contact's number (NaN included) reads as Hunt-Crossley, the default."""
    if code == CONTACT_KELVIN_VOIGT:
        return CONTACT_KELVIN_VOIGT
    return CONTACT_RELAXING if code == CONTACT_RELAXING else CONTACT_HUNT_CROSSLEY


def contact_forces(model: int, x: NDArray[np.float64], xdot: NDArray[np.float64],
                   K: NDArray[np.float64] | float, B: NDArray[np.float64] | float,
                   n: NDArray[np.float64] | float) -> NDArray[np.float64]:
    """:func:`contact_force` over arrays [N], shape of ``x``; the parameters may vary per sample
    (for the analysis: a record's estimates against its states)."""
    x = np.asarray(x, float)
    xdot = np.asarray(xdot, float)
    with np.errstate(invalid="ignore", over="ignore"):
        if model == CONTACT_KELVIN_VOIGT:
            return np.where(x > 0.0, np.maximum(K * x + B * xdot, 0.0), 0.0)  # k x + b xdot
        xn = np.where(x > 0.0, np.abs(x) ** n, 0.0)
        return np.maximum(K * xn + B * xn * xdot, 0.0)  # K x^n + B x^n xdot


def contact_jacobians(model: int, x: NDArray[np.float64], xdot: NDArray[np.float64], K: float,
                      B: float, n: float) -> NDArray[np.float64]:
    """``dF/d[K, B, n]`` of :func:`contact_forces`, shape (N, 3), zero where the force is (out
    of contact, or a release that clips it); the ``n`` column is zero for Kelvin-Voigt."""
    x = np.asarray(x, float)
    xdot = np.asarray(xdot, float)
    on = x > 0.0
    J = np.zeros((x.size, 3))
    if model == CONTACT_KELVIN_VOIGT:
        on &= K * x + B * xdot > 0.0
        J[on, 0] = x[on]
        J[on, 1] = xdot[on]
        return J
    xn = np.where(on, np.abs(x) ** n, 0.0)
    f = K * xn + B * xn * xdot
    on &= f > 0.0
    J[on, 0] = xn[on]
    J[on, 1] = xn[on] * xdot[on]
    J[on, 2] = f[on] * np.log(x[on])
    return J
