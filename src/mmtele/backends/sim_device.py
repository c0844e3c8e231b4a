"""The simulated haptic device as a backend: a scripted operator, as a position source or as a
hand holding the device.

The backend speaks the seam's device rows (:mod:`mmtele.seam`): each tick the operator
side reads a :class:`~mmtele.seam.DeviceState` with :func:`sim_device_read` and writes
the forces to render with :func:`sim_device_write`. Nothing here renders.

**Position source** (``hand_mode = 0``, the thesis's setting). The device follows the script
(:mod:`mmtele.physics.script`) exactly; the forces written are felt by nobody.

**Hand** (``hand_mode = 1``). The operator's hand is an impedance that pulls the device's handle
toward the intended motion ``p_i`` (the script) and feels the rendered force ``f_r`` (Hogan 1985;
Kuchenbecker, Park & Niemeyer 2003)::

    M_d a_d = K_h e + B_h de/dt + I_h integral(e) + f_r,    e = p_i - p_d

with ``M_d`` the device's handle mass with the hand's, and likewise on the gripper DoF with the
fingers' impedance and the rendered finger force (which pushes the gripper open). The integral
term is the operator's own slow correction: a hand holds a weight or a squeeze where it means to,
instead of yielding by ``f / K`` (a 6.5 N grip against 300 N/m would open the gripper by 2 cm and
let the object slip). Defaults: a handle of 0.3 kg (omega.7, 0.2 kg apparent, with a hand's share),
``K_h = 400 N/m`` and ``B_h = 5 N s/m`` (a relaxed grasp; 100-600 N/m and 2-8 N s/m in
Kuchenbecker et al. 2003); gripper 0.02 kg, 300 N/m, 2 N s/m (fingertip impedance, Hajian & Howe
1997). Integrator: semi-implicit Euler.
"""

from __future__ import annotations

from enum import IntEnum
from typing import NamedTuple

import numpy as np
from numba import njit
from numpy.typing import NDArray

from mmtele.seam import DeviceBackend, DeviceCommand, DeviceState


class HandParams(NamedTuple):
    """The operator's hand and the device it holds (SI units)."""

    handle_mass: float  # [kg]
    K_h: float  # hand stiffness [N/m]
    B_h: float  # hand damping [N s/m]
    grip_mass: float  # [kg]
    K_g: float  # finger stiffness [N/m]
    B_g: float  # finger damping [N s/m]
    I_h: float  # the hand's integral correction [N/(m s)]
    I_g: float  # the fingers' [N/(m s)]


class Hand(IntEnum):
    """The hand's own state: its integrated errors."""

    INT_P = 0  # the hand's integrated position error [m s], 3
    INT_W = 3  # the fingers' [m s]
    N = 4


class Script(NamedTuple):
    """The operator's sampled intent: ``p``, ``v``, ``a`` (R, 3); ``w``, ``wdot`` (R,). A tape
    of R rows that tick ``k`` reads at row ``k % R`` (:mod:`mmtele.simulation.tapes` writes the
    rows ahead of the ticks); past the script's ``n`` samples it holds its last."""

    p: NDArray[np.float64]
    v: NDArray[np.float64]
    a: NDArray[np.float64]
    w: NDArray[np.float64]
    wdot: NDArray[np.float64]
    n: int  # samples in the whole script


@njit(cache=True, inline="always")
def script_row(sp: Script, k: int) -> int:
    """The tape row that holds the script's sample for tick ``k``."""
    return min(k, sp.n - 1) % sp.p.shape[0]


class SimDevice(NamedTuple):
    """The simulated device: its state (a DeviceState row), the hand and the script."""

    state: NDArray[np.float64]  # DeviceState
    hand: NDArray[np.float64]  # Hand
    hp: HandParams
    script: Script
    hand_mode: int  # 0: the script is the device (position source); 1: a hand drives it
    h: float  # step [s]


def device_state_init(p0: NDArray[np.float64], w0: float) -> NDArray[np.float64]:
    """The device at rest at ``p0`` with the gripper at ``w0``."""
    d = np.zeros(int(DeviceState.N))
    d[DeviceState.P:DeviceState.P + 3] = p0
    d[DeviceState.W] = w0
    return d


@njit(cache=True, inline="always")
def sim_device_read(k: int, be: SimDevice, state: NDArray[np.float64]) -> None:
    """The device's state at tick ``k`` into ``state`` (a position source is at the script's
    sample ``k``; past the script's end it holds still)."""
    ds = be.state
    ds[DeviceState.STAMP] = k * be.h
    if be.hand_mode == 0:
        sp = be.script
        p, v, a = sp.p, sp.v, sp.a
        j = script_row(sp, k)
        for i in range(3):
            ds[DeviceState.P + i] = p[j, i]
            ds[DeviceState.V + i] = v[j, i]
            ds[DeviceState.A + i] = a[j, i]
        ds[DeviceState.W] = sp.w[j]
        ds[DeviceState.WDOT] = sp.wdot[j]
    for i in range(state.shape[0]):
        state[i] = ds[i]


@njit(cache=True, inline="always")
def sim_device_write(k: int, be: SimDevice, force: NDArray[np.float64]) -> None:
    """Render ``force`` (DeviceCommand) for tick ``k``: with a hand, the handle and gripper move
    one tick under the hand's pull and the force."""
    if be.hand_mode == 0:
        return
    ds, hs, hp, sp, h = be.state, be.hand, be.hp, be.script, be.h
    p_i, v_i = sp.p, sp.v
    j = script_row(sp, k)
    for i in range(3):
        v_old = ds[DeviceState.V + i]
        e = p_i[j, i] - ds[DeviceState.P + i]
        hs[Hand.INT_P + i] += h * e
        f = (hp.K_h * e + hp.B_h * (v_i[j, i] - ds[DeviceState.V + i])
             + hp.I_h * hs[Hand.INT_P + i] + force[DeviceCommand.F_HAND + i])
        ds[DeviceState.V + i] += h * f / hp.handle_mass  # M_d a_d = K_h e + ... + f_r
        ds[DeviceState.P + i] += h * ds[DeviceState.V + i]
        ds[DeviceState.A + i] = (ds[DeviceState.V + i] - v_old) / h
    e = sp.w[j] - ds[DeviceState.W]
    hs[Hand.INT_W] += h * e
    fg = (hp.K_g * e + hp.B_g * (sp.wdot[j] - ds[DeviceState.WDOT]) + hp.I_g * hs[Hand.INT_W]
          + force[DeviceCommand.F_FINGER])  # the finger force pushes the gripper open
    ds[DeviceState.WDOT] += h * fg / hp.grip_mass
    ds[DeviceState.W] += h * ds[DeviceState.WDOT]


class SimDeviceBackend(DeviceBackend):
    """The simulated device as a :class:`~mmtele.seam.DeviceBackend`,
    for the general path."""

    def __init__(self, be: SimDevice) -> None:
        self.be = be

    def read(self, k: int, state: NDArray[np.float64]) -> None:
        sim_device_read(k, self.be, state)

    def write(self, k: int, force: NDArray[np.float64]) -> None:
        sim_device_write(k, self.be, force)
