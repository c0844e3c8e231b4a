"""Passive rendering through a proxy: the operator side's renderer when a hand closes the loop.

**Passive hand force** (Colgate, Stanley & Brown 1995; Adams & Hannaford 1999). The object's
inertial load is rendered through a virtual coupling (stiffness ``k_c``, damping ``b_c``) to a
locally simulated proxy of mass ``m_hat`` under gravity::

    f_c = k_c (p_d - p_p) + b_c (v_d - v_p),   m_hat a_p = f_c + m_hat g,   f_r = -f_c

so at steady motion ``f_r = -m_hat (a - g)``, as the inertial model says, but no acceleration is
ever differentiated: the proxy and the coupling are a passive mechanical system.

**Finger force**: the contact model the packet names (:mod:`mmtele.models.contact`), at the
device gripper's penetration ``x = (w0_hat - w) / 2`` and rate. A relaxing contact
(:mod:`mmtele.models.relaxing`) adds its branch's force ``k_r u``, whose strain ``u`` evolves here
from the local penetration on every time constant of the grid
(:func:`~mmtele.models.relaxing.strains_step`) and is read at the packet's ``tau_r``, so the
operator feels the relaxation without delay: ``du/dt = xdot - u / tau``, exact over the tick.

**Updates that do not inject energy.** A new mass changes the proxy's kinetic energy by
``(m_new - m_old) |v_p|^2 / 2`` and new contact parameters change the finger's stored energy by
``V(x; theta_new) - V(x; theta_old)``. The rendered parameters therefore move toward the received
ones at a bounded rate (``rate``, a fraction per second), so each tick's update energy is at most
``rate h`` times the stored energy; every tick's update energy is measured and summed. A packet
that names another contact model than the one rendered switches model at once when the finger is
out of contact. In contact, Hunt-Crossley and the relaxing contact share their elastic branch:
Hunt-Crossley is rendered as the relaxing contact with no branch, and a switch between them moves
only the branch's stiffness, at the same bounded rate and with its energy ``dk_r u^2 / 2``
counted (a grip that never opens still gets the class the robot side chose; held at the old
class, a select run rendered the first seconds' Hunt-Crossley fit all run, 20 % off the object).
A switch to or from Kelvin-Voigt waits until the finger is out of contact, so it never changes
the stored energy.

**Trust.** Parameter packets carry the robot side's identifiability bits and standard deviations;
a sub-model the robot side does not vouch for (:func:`packet_trust`) is followed at ``unsure``
times the rate, so a poorly determined estimate does not modulate the rendered force as it moves.

Inputs: the device's state (:class:`~mmtele.seam.DeviceState`), the newest parameter
packet; state: :class:`Rendered`; output: the raw forces of :class:`~mmtele.operator.render.Render`.
"""

from __future__ import annotations

import math
from enum import IntEnum
from typing import NamedTuple

import numpy as np
from numba import njit
from numpy.typing import NDArray

from mmtele.channel.packets import ParamPacket
from mmtele.models.contact import (
    CONTACT_HUNT_CROSSLEY,
    CONTACT_RELAXING,
    contact_model_of,
    contact_potential,
)
from mmtele.models.relaxing import N_GRID, TAU_GRID, strain_at, strains_step
from mmtele.operator.render import (
    Render,
    RenderParams,
    clamp_to_device,
    rendered_finger_force,
)
from mmtele.seam import DeviceState


class CouplingParams(NamedTuple):
    k_c: float  # virtual coupling stiffness [N/m]
    b_c: float  # virtual coupling damping [N s/m]
    rate: float  # fraction per second by which rendered parameters may move toward new ones
    unsure: float = 0.2  # the fraction of ``rate`` for parameters the packet does not vouch for


class Rendered(IntEnum):
    """The renderer's state vector: the proxy and the parameters it renders."""

    P_PROXY = 0  # proxy position [m], 3
    V_PROXY = 3  # proxy velocity [m/s], 3
    M = 6  # rendered mass [kg]
    K = 7  # rendered contact parameters
    B = 8
    N_EXP = 9
    W0 = 10
    CONTACT = 11  # the rendered contact model (mmtele.models.contact)
    E_UPDATE = 12  # energy the parameter updates added [J], summed over positive steps
    READY = 13  # 1 once rendered parameters exist
    K_R = 14  # rendered relaxing branch: stiffness [N/m] (0: none)
    TAU_R = 15  # its time constant [s]
    U = 16  # its spring's strain [m] on each time constant of the grid, N_GRID (13) entries
    N = 29


N_RENDERED = int(Rendered.N)


def rendered_init(p0: NDArray[np.float64]) -> NDArray[np.float64]:
    """No parameters yet; the proxy on the handle at ``p0``."""
    r = np.zeros(N_RENDERED)
    r[Rendered.P_PROXY:Rendered.P_PROXY + 3] = p0
    return r


KR_DROP = 1.0
"""Branch stiffness [N/m] below which a fading branch is dropped (a 3 mm strain then carries
3 mN): the bounded rate moves a stiffness toward zero geometrically and never reaches it."""


@njit(cache=True)
def _approach(now: float, target: float, step: float) -> float:
    """Move ``now`` toward ``target`` by at most ``step`` times ``max(|now|, |target|)``."""
    lim = step * max(abs(now), abs(target))
    return now + min(max(target - now, -lim), lim)


@njit(cache=True)
def _branch_of(params: NDArray[np.float64]) -> tuple[float, float]:
    """The packet's branch: ``(k_r, tau_r)``, ``(0, 1)`` where it has none."""
    k = params[ParamPacket.K_R]
    tau = params[ParamPacket.TAU_R]
    if not (math.isfinite(k) and math.isfinite(tau) and k >= 0.0 and tau > 0.0):
        return 0.0, 1.0
    return k, tau


@njit(cache=True)
def rendered_params_step(rs: NDArray[np.float64], params: NDArray[np.float64], m: float,
                         x: float, cp: CouplingParams, h: float, trust_flex: float = 1.0,
                         trust_m: float = 1.0) -> None:
    """Move the rendered parameters toward the packet's (mass ``m`` [kg]) at the bounded rate
    (times the trust in each sub-model, 0-1), and add the energy of the change (kinetic for the
    mass, elastic at penetration ``x`` [m] for the contact)."""
    K = params[ParamPacket.K]
    B = params[ParamPacket.B]
    n = params[ParamPacket.N_EXP]
    w0 = params[ParamPacket.W0]
    model = float(contact_model_of(params[ParamPacket.CONTACT]))
    k_r, tau_r = _branch_of(params)
    if model == CONTACT_HUNT_CROSSLEY:
        k_r = 0.0  # a Hunt-Crossley packet renders no branch (select sends one all along)
    if rs[Rendered.READY] < 0.5:
        rs[Rendered.M] = m
        rs[Rendered.K] = K
        rs[Rendered.B] = B
        rs[Rendered.N_EXP] = n
        rs[Rendered.W0] = w0
        rs[Rendered.CONTACT] = model
        rs[Rendered.K_R] = k_r
        rs[Rendered.TAU_R] = tau_r
        rs[Rendered.READY] = 1.0
        return
    if model != rs[Rendered.CONTACT]:
        if x <= 0.0:  # out of contact the stored energy is zero in any model: switch at once
            rs[Rendered.K] = K
            rs[Rendered.B] = B
            rs[Rendered.N_EXP] = n
            rs[Rendered.K_R] = k_r
            rs[Rendered.TAU_R] = tau_r
            rs[Rendered.CONTACT] = model
        elif _same_elastic(model, rs[Rendered.CONTACT]):
            # Hunt-Crossley is the relaxing contact with no branch: render the relaxing one,
            # its branch's stiffness moving at the bounded rate toward the new class's (0 for
            # Hunt-Crossley), and drop the branch once it carries nothing. A grip that never
            # leaves the object still gets the class the robot side chose, without a step.
            rs[Rendered.CONTACT] = float(CONTACT_RELAXING)
        else:  # in contact: hold the contact parameters until the finger leaves
            K = rs[Rendered.K]
            B = rs[Rendered.B]
            n = rs[Rendered.N_EXP]
            k_r = rs[Rendered.K_R]
            tau_r = rs[Rendered.TAU_R]
    c = int(rs[Rendered.CONTACT])
    step = cp.rate * h * trust_flex
    step_m = cp.rate * h * trust_m
    v2 = 0.0
    for i in range(3):
        v2 += rs[Rendered.V_PROXY + i] ** 2
    m_new = _approach(rs[Rendered.M], m, step_m)
    V_old = contact_potential(c, x, rs[Rendered.K], rs[Rendered.N_EXP])
    K_new = _approach(rs[Rendered.K], K, step)
    n_new = _approach(rs[Rendered.N_EXP], n, step)
    kr_new = _approach(rs[Rendered.K_R], k_r, step)
    u = strain_at(rs[Rendered.U:Rendered.U + N_GRID], TAU_GRID, rs[Rendered.TAU_R]) \
        if rs[Rendered.TAU_R] > 0.0 else 0.0
    dE = 0.5 * (m_new - rs[Rendered.M]) * v2 + contact_potential(c, x, K_new, n_new) - V_old
    if c == CONTACT_RELAXING:  # the branch's spring, k_r u^2 / 2, where it is rendered
        dE += 0.5 * (kr_new - rs[Rendered.K_R]) * u * u
    if dE > 0.0:
        rs[Rendered.E_UPDATE] += dE
    rs[Rendered.M] = m_new
    rs[Rendered.K] = K_new
    rs[Rendered.N_EXP] = n_new
    rs[Rendered.B] = _approach(rs[Rendered.B], B, step)
    rs[Rendered.W0] = _approach(rs[Rendered.W0], w0, step)
    rs[Rendered.K_R] = kr_new
    rs[Rendered.TAU_R] = _approach(rs[Rendered.TAU_R], tau_r, step)  # stores no energy
    if c == CONTACT_RELAXING and model == CONTACT_HUNT_CROSSLEY and kr_new < KR_DROP \
            and abs(kr_new * u) < KR_DROP * 1e-3:
        # the branch carries under a millinewton and can carry no more than a few: drop it
        rs[Rendered.K_R] = 0.0
        rs[Rendered.CONTACT] = float(CONTACT_HUNT_CROSSLEY)


@njit(cache=True)
def _same_elastic(a: float, b: float) -> bool:
    """Whether contact classes ``a`` and ``b`` share the elastic branch (Hunt-Crossley and the
    relaxing contact, whose elastic branch is Hunt-Crossley's), so that one can become the
    other in contact through the branch's stiffness alone."""
    hc, rel = float(CONTACT_HUNT_CROSSLEY), float(CONTACT_RELAXING)
    return (a == hc and b == rel) or (a == rel and b == hc)


@njit(cache=True, inline="always")
def stable_proxy_mass(cp: CouplingParams, h: float) -> float:
    """The lightest proxy [kg] the coupling can step at ``h`` [s]: the proxy's explicit step is
    stable while ``(k_c h^2 + 2 b_c h) / m < 4``; this is twice that bound (19 g for the default
    coupling at 1 kHz). A lighter estimate (an object still being weighed, or a wrong one) is
    rendered as this mass: below it the proxy's step diverges, and the handle force with it."""
    return 0.5 * (cp.k_c * h * h + 2.0 * cp.b_c * h)


@njit(cache=True)
def coupled_render(rs: NDArray[np.float64], ds: NDArray[np.float64], cp: CouplingParams,
                   rp: RenderParams, h: float,
                   f_hand: NDArray[np.float64]) -> float:
    """Step the proxy and return the finger force [N] on the device; the handle force [N] goes
    into ``f_hand`` (3,). Both before the device's clamp and the fade."""
    m = max(rs[Rendered.M], stable_proxy_mass(cp, h))
    g_W = (rp.g_x, rp.g_y, rp.g_z)
    for i in range(3):
        fc = cp.k_c * (ds[DeviceState.P + i] - rs[Rendered.P_PROXY + i]) + cp.b_c * (
            ds[DeviceState.V + i] - rs[Rendered.V_PROXY + i])  # f_c = k_c dp + b_c dv
        f_hand[i] = -fc / rp.hand_force_scale  # the coupling's reaction on the handle
        rs[Rendered.V_PROXY + i] += h * (fc / m + g_W[i])  # m a_p = f_c + m g
        rs[Rendered.P_PROXY + i] += h * rs[Rendered.V_PROXY + i]
    x = 0.5 * (rs[Rendered.W0] - ds[DeviceState.W])
    xdot = -0.5 * ds[DeviceState.WDOT]
    strains = rs[Rendered.U:Rendered.U + N_GRID]
    f = rendered_finger_force(int(rs[Rendered.CONTACT]), x, xdot, rs[Rendered.K], rs[Rendered.B],
                              rs[Rendered.N_EXP], rs[Rendered.K_R], rs[Rendered.TAU_R], strains)
    strains_step(strains, TAU_GRID, x, xdot, h)
    return f / rp.grip_force_scale


@njit(cache=True)
def kinetic_and_coupling_energy(rs: NDArray[np.float64], ds: NDArray[np.float64],
                                handle_mass: float, cp: CouplingParams) -> float:
    """Energy [J] stored on the operator side's hand port: handle (of mass ``handle_mass``
    [kg]) and proxy kinetic energy and the coupling spring (for the energy tests)."""
    e = 0.0
    for i in range(3):
        e += 0.5 * handle_mass * ds[DeviceState.V + i] ** 2
        e += 0.5 * rs[Rendered.M] * rs[Rendered.V_PROXY + i] ** 2
        e += 0.5 * cp.k_c * (ds[DeviceState.P + i] - rs[Rendered.P_PROXY + i]) ** 2
    return e


@njit(cache=True)
def packet_trust(params: NDArray[np.float64], sub: int, unsure: float) -> float:
    """How far the operator side trusts a sub-model of a parameter packet (0: flexible, 1:
    inertial): 1 when the robot side vouches for it (every identifiability bit of K and n, or of
    m, set, and a relative standard deviation of K or m within 10 %) or does not assess it (the
    thesis's estimators, flags -1); ``unsure`` otherwise, so a model the robot side cannot pin
    down is followed slowly instead of rendered as it wanders."""
    flags = params[ParamPacket.FLAGS_FLEX if sub == 0 else ParamPacket.FLAGS_INERT]
    if not flags >= 0.0:  # -1 or NaN: not assessed
        return 1.0
    bits = int(flags)
    need = 0b101 if sub == 0 else 0b1  # K and n; m
    if bits & need != need:
        return unsure
    std = params[ParamPacket.STD_K if sub == 0 else ParamPacket.STD_M]
    value = params[ParamPacket.K if sub == 0 else ParamPacket.M]
    if std == std and value != 0.0 and abs(std / value) > 0.1:  # std == std: not NaN
        return unsure
    return 1.0


@njit(cache=True)
def render_coupled(rs: NDArray[np.float64], ds: NDArray[np.float64],
                   params: NDArray[np.float64], have: bool, cp: CouplingParams,
                   rp: RenderParams, h: float,
                   out: NDArray[np.float64]) -> None:
    """The operator side with a hand: rendered parameters follow the packet at a bounded rate,
    the hand force comes through the proxy's coupling, both are clamped to the device."""
    for i in range(out.shape[0]):
        out[i] = 0.0
    if not have:
        for i in range(3):  # no model yet: the proxy rides on the handle
            rs[Rendered.P_PROXY + i] = ds[DeviceState.P + i]
            rs[Rendered.V_PROXY + i] = ds[DeviceState.V + i]
        return
    m = 0.0
    for i in range(3):
        m += params[ParamPacket.M + i] / 3.0
    x = 0.5 * (rs[Rendered.W0] - ds[DeviceState.W]) if rs[Rendered.READY] > 0.5 else 0.0
    rendered_params_step(rs, params, max(m, 1e-6), x, cp, h, packet_trust(params, 0, cp.unsure),
                         packet_trust(params, 1, cp.unsure))
    f_hand = out[Render.F_HAND_RAW:Render.F_HAND_RAW + 3]
    out[Render.F_FINGER_RAW] = coupled_render(rs, ds, cp, rp, h, f_hand)
    clamp_to_device(rp, out)
