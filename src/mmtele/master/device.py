"""The operator side as a closed loop: a hand holding the device, and passive rendering through a
proxy.

**Hand and device.** The operator's hand is an impedance that pulls the device's handle toward the
intended motion ``p_i`` (the script) and feels the rendered force ``f_r`` (Hogan 1985;
Kuchenbecker, Park & Niemeyer 2003)::

    M_d a_d = K_h e + B_h de/dt + I_h integral(e) + f_r,    e = p_i - p_d

with ``M_d`` the device's handle mass with the hand's, and likewise on the gripper DoF with the
fingers' impedance and the rendered finger force (which pushes the gripper open). The integral
term is the operator's own slow correction: a hand holds a weight or a squeeze where it means to,
instead of yielding by ``f / K`` (a 6.5 N grip against 300 N/m would open the gripper by 2 cm and
let the object slip). Defaults: a
handle of 0.3 kg (omega.7, 0.2 kg apparent, with a hand's share), ``K_h = 400 N/m`` and
``B_h = 5 N s/m`` (a relaxed grasp; 100-600 N/m and 2-8 N s/m in Kuchenbecker et al. 2003);
gripper 0.02 kg, 300 N/m, 2 N s/m (fingertip impedance, Hajian & Howe 1997). The device's state,
not the script, is what the operator side commands.

**Passive hand force** (Colgate, Stanley & Brown 1995; Adams & Hannaford 1999). The object's
inertial load is rendered through a virtual coupling (stiffness ``k_c``, damping ``b_c``) to a
locally simulated proxy of mass ``m_hat`` under gravity::

    f_c = k_c (p_d - p_p) + b_c (v_d - v_p),   m_hat a_p = f_c + m_hat g,   f_r = -f_c

so at steady motion ``f_r = -m_hat (a - g)``, as the inertial model says, but no acceleration is
ever differentiated: the proxy and the coupling are a passive mechanical system.

**Updates that do not inject energy.** A new mass changes the proxy's kinetic energy by
``(m_new - m_old) |v_p|^2 / 2`` and new contact parameters change the finger's stored energy by
``V(x; theta_new) - V(x; theta_old)``. The rendered parameters therefore move toward the received
ones at a bounded rate (``rate``, a fraction per second), so each tick's update energy is at most
``rate h`` times the stored energy; every tick's update energy is measured and summed.

**Trust.** Parameter packets carry the robot side's identifiability bits and standard deviations;
a sub-model the robot side does not vouch for (:func:`packet_trust`) is followed at ``unsure``
times the rate, so a poorly determined estimate does not modulate the rendered force as it moves.
"""

from __future__ import annotations

from enum import IntEnum
from typing import NamedTuple

import numpy as np
from numba import njit
from numpy.typing import NDArray

from mmtele.channel.packets import ParamPacket
from mmtele.master.local_models import Render, RenderParams, clamp_to_device
from mmtele.models.hunt_crossley import hc_force, hc_potential


class HandParams(NamedTuple):
    handle_mass: float  # [kg]
    K_h: float  # hand stiffness [N/m]
    B_h: float  # hand damping [N s/m]
    grip_mass: float  # [kg]
    K_g: float  # finger stiffness [N/m]
    B_g: float  # finger damping [N s/m]
    I_h: float  # the hand's integral correction [N/(m s)]
    I_g: float  # the fingers' [N/(m s)]
    k_c: float  # virtual coupling stiffness [N/m]
    b_c: float  # virtual coupling damping [N s/m]
    rate: float  # fraction per second by which rendered parameters may move toward new ones
    unsure: float = 0.2  # the fraction of ``rate`` for parameters the packet does not vouch for


class Dev(IntEnum):
    """The operator side's state vector."""

    P = 0  # handle position [m], 3
    V = 3  # handle velocity [m/s], 3
    W = 6  # gripper opening, as a commanded width [m]
    WDOT = 7
    P_PROXY = 8  # proxy position [m], 3
    V_PROXY = 11  # proxy velocity [m/s], 3
    M = 14  # rendered mass [kg]
    K = 15  # rendered contact parameters
    B = 16
    N_EXP = 17
    W0 = 18
    E_UPDATE = 19  # energy the parameter updates added [J], summed over positive steps
    READY = 20  # 1 once rendered parameters exist
    INT_P = 21  # the hand's integrated position error [m s], 3
    INT_W = 24  # the fingers' [m s]
    N = 25


N_DEV = int(Dev.N)


def device_init(p0: NDArray[np.float64], w0: float) -> NDArray[np.float64]:
    """The device at rest at ``p0`` with the gripper at ``w0``; the proxy on the handle."""
    d = np.zeros(N_DEV)
    d[Dev.P:Dev.P + 3] = p0
    d[Dev.P_PROXY:Dev.P_PROXY + 3] = p0
    d[Dev.W] = w0
    return d


@njit(cache=True)
def _approach(now: float, target: float, step: float) -> float:
    """Move ``now`` toward ``target`` by at most ``step`` times ``max(|now|, |target|)``."""
    lim = step * max(abs(now), abs(target))
    return now + min(max(target - now, -lim), lim)


@njit(cache=True)
def rendered_params_step(dev: NDArray[np.float64], K: float, B: float, n: float, w0: float,
                         m: float, x: float, hp: HandParams, h: float, trust_flex: float = 1.0,
                         trust_m: float = 1.0) -> None:
    """Move the rendered parameters toward the received ones at the bounded rate (times the
    trust in each sub-model, 0-1), and add the energy of the change (kinetic for the mass,
    elastic at penetration ``x`` for the contact)."""
    if dev[Dev.READY] < 0.5:
        dev[Dev.M] = m
        dev[Dev.K] = K
        dev[Dev.B] = B
        dev[Dev.N_EXP] = n
        dev[Dev.W0] = w0
        dev[Dev.READY] = 1.0
        return
    step = hp.rate * h * trust_flex
    step_m = hp.rate * h * trust_m
    v2 = 0.0
    for i in range(3):
        v2 += dev[Dev.V_PROXY + i] ** 2
    m_new = _approach(dev[Dev.M], m, step_m)
    V_old = hc_potential(x, dev[Dev.K], dev[Dev.N_EXP])
    K_new = _approach(dev[Dev.K], K, step)
    n_new = _approach(dev[Dev.N_EXP], n, step)
    dE = 0.5 * (m_new - dev[Dev.M]) * v2 + hc_potential(x, K_new, n_new) - V_old
    if dE > 0.0:
        dev[Dev.E_UPDATE] += dE
    dev[Dev.M] = m_new
    dev[Dev.K] = K_new
    dev[Dev.N_EXP] = n_new
    dev[Dev.B] = _approach(dev[Dev.B], B, step)
    dev[Dev.W0] = _approach(dev[Dev.W0], w0, step)


@njit(cache=True)
def coupled_render(dev: NDArray[np.float64], g_W: NDArray[np.float64], hp: HandParams,
                   grip_force_scale: float, hand_force_scale: float, h: float,
                   f_hand: NDArray[np.float64]) -> float:
    """Step the proxy and return the finger force [N] on the device; the handle force [N] goes
    into ``f_hand`` (3,). Both before the device's clamp and the fade."""
    m = dev[Dev.M]
    for i in range(3):
        fc = hp.k_c * (dev[Dev.P + i] - dev[Dev.P_PROXY + i]) + hp.b_c * (
            dev[Dev.V + i] - dev[Dev.V_PROXY + i])  # f_c = k_c dp + b_c dv
        f_hand[i] = -fc / hand_force_scale  # the coupling's reaction on the handle
        dev[Dev.V_PROXY + i] += h * (fc / m + g_W[i])  # m a_p = f_c + m g
        dev[Dev.P_PROXY + i] += h * dev[Dev.V_PROXY + i]
    x = 0.5 * (dev[Dev.W0] - dev[Dev.W])
    xdot = -0.5 * dev[Dev.WDOT]
    return hc_force(x, xdot, dev[Dev.K], dev[Dev.B], dev[Dev.N_EXP]) / grip_force_scale


@njit(cache=True)
def hand_device_step(dev: NDArray[np.float64], p_i: NDArray[np.float64],
                     v_i: NDArray[np.float64], w_i: float, wdot_i: float,
                     f_hand: NDArray[np.float64], f_finger: float, hp: HandParams,
                     h: float) -> None:
    """Advance the handle and gripper one tick under the hand's pull and the rendered forces
    (semi-implicit Euler)."""
    for i in range(3):
        e = p_i[i] - dev[Dev.P + i]
        dev[Dev.INT_P + i] += h * e
        f = (hp.K_h * e + hp.B_h * (v_i[i] - dev[Dev.V + i]) + hp.I_h * dev[Dev.INT_P + i]
             + f_hand[i])
        dev[Dev.V + i] += h * f / hp.handle_mass
        dev[Dev.P + i] += h * dev[Dev.V + i]
    e = w_i - dev[Dev.W]
    dev[Dev.INT_W] += h * e
    fg = (hp.K_g * e + hp.B_g * (wdot_i - dev[Dev.WDOT]) + hp.I_g * dev[Dev.INT_W]
          + f_finger)  # the finger force pushes the gripper open, toward larger w
    dev[Dev.WDOT] += h * fg / hp.grip_mass
    dev[Dev.W] += h * dev[Dev.WDOT]


@njit(cache=True)
def kinetic_and_coupling_energy(dev: NDArray[np.float64], hp: HandParams) -> float:
    """Energy [J] stored on the operator side's hand port: handle and proxy kinetic energy and the
    coupling spring (for the energy tests)."""
    e = 0.0
    for i in range(3):
        e += 0.5 * hp.handle_mass * dev[Dev.V + i] ** 2
        e += 0.5 * dev[Dev.M] * dev[Dev.V_PROXY + i] ** 2
        e += 0.5 * hp.k_c * (dev[Dev.P + i] - dev[Dev.P_PROXY + i]) ** 2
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
def render_coupled(dev: NDArray[np.float64], params: NDArray[np.float64], have: bool,
                   g_W: NDArray[np.float64], rp: RenderParams, hp: HandParams, h: float,
                   out: NDArray[np.float64]) -> None:
    """The operator side with a hand: rendered parameters follow the packet at a bounded rate,
    the hand force comes through the proxy's coupling, both are clamped to the device."""
    for i in range(out.shape[0]):
        out[i] = 0.0
    if not have:
        for i in range(3):  # no model yet: the proxy rides on the handle
            dev[Dev.P_PROXY + i] = dev[Dev.P + i]
            dev[Dev.V_PROXY + i] = dev[Dev.V + i]
        return
    m = 0.0
    for i in range(3):
        m += params[ParamPacket.M + i] / 3.0
    x = 0.5 * (dev[Dev.W0] - dev[Dev.W]) if dev[Dev.READY] > 0.5 else 0.0
    rendered_params_step(dev, params[ParamPacket.K], params[ParamPacket.B],
                         params[ParamPacket.N_EXP], params[ParamPacket.W0], max(m, 1e-6), x,
                         hp, h, packet_trust(params, 0, hp.unsure),
                         packet_trust(params, 1, hp.unsure))
    f_hand = out[Render.F_HAND_RAW:Render.F_HAND_RAW + 3]
    out[Render.F_FINGER_RAW] = coupled_render(dev, g_W, hp, rp.grip_force_scale,
                                              rp.hand_force_scale, h, f_hand)
    clamp_to_device(rp, out)
