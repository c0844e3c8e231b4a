"""The classic bilateral architectures, as baselines for model-mediated teleoperation (MMT).

All three close the force loop across the network, on the same simulator, operator (a hand on the
device, :mod:`mmtele.backends.sim_device`) and channel as MMT; only what crosses the channel and
how the operator side turns it into force differ. Four power ports, each one degree of freedom
group: the handle (3 axes) and the gripper (its width ``w``) at each end. Sign conventions, the
same at both ends: the flow ``v`` is the motion toward the robot (the handle's velocity; the
gripper's ``dw/dt``), the effort ``F`` is the force the port's side of the teleoperator meets:

- robot side: ``F_s`` is the force the robot applies to the object, as its sensors read it: the
  wrist wrench for the handle, ``-F1`` for the gripper (the object pushes the fingers open);
- operator side: the rendered force on the device is ``-F_m``.

So ``F v`` is the power flowing toward the object at either end.

**Direct force reflection** (position-force; Lawrence 1993's two-channel position-force
architecture): the robot tracks the delayed device pose; the measured forces come back and are
rendered as they are, scaled to the device, with a damping injection ``b_d`` at the device
(``operator_side.dfr``). Any delay in the loop turns the reflected stiffness into an active element
(Colgate & Schenkel 1997: a sampled stiffness ``k`` needs damping ``b > k T / 2`` with ``T`` the
loop's delay), so the damping is designed for the loop at zero network delay and the architecture
turns unstable once the round trip grows: the delay study names where.

**Wave variables** (Niemeyer & Slotine 1991). Each end encodes its flow and effort as waves of
impedance ``b``::

    u = (F + b v) / sqrt(2 b),   w = (F - b v) / sqrt(2 b),   F v = (u^2 - w^2) / 2

The operator side sends ``u_m = sqrt(2b) v_m + w_m`` and feels ``F_m = b v_m + sqrt(2b) w_m``; the
robot side, given ``u_s``, commands ``v_s = (sqrt(2b) u_s - F_s) / b`` and returns
``w_s = sqrt(2/b) F_s - u_s``. With a constant delay ``T`` the channel stores
``(1/2) int_{t-T}^t (u_m^2 + w_s^2)`` and is passive at any delay, if both ends are. Three details
make the ends so in discrete time: each end low-passes the waves it receives (first order,
``operator_side.wave.filter``; its gain is at most 1, so it stays passive, and it stops the wave
bouncing between the ends at the Nyquist rate); the handle's effort is the robot's own tracking
controller's force, ``kp (p_s - p) + kd (v_s - v)``, solved with ``v_s`` at once (a spring-damper to
a passive arm), not the wrist sensor seen through its latency; the gripper is commanded as a
velocity source (``w_cmd = w + v_s / k_w`` through its servo), with the measured finger force as
its effort plus a damping ``d`` (``operator_side.wave.grip_damping``): the measured force
arrives a few milliseconds late, and a stiffness ``k`` seen through a lag ``T`` has the impedance
``k e^{-sT} / s``, whose real part ``-k sin(wT) / w`` reaches ``-k T``; ``d >= k T`` (about 5 N s/m
for the 1.6 kN/m grip at the device and 3 ms) makes the port passive. A lost packet holds the last
wave. The impedances are
``operator_side.wave.{hand,grip}_impedance``; a gripper impedance above the device's ``m / h``
(20 N s/m) cannot be rendered. The price is the robot's own inertia and damping in what the
operator feels, and position drift between the two ends.

**Time-domain passivity approach** (Hannaford & Ryu 2002; Ryu, Kwon & Hannaford 2004). Direct
force reflection, with the same low-pass but without the damping injection, and a passivity
observer and controller at each of the device's ports. The observer sums the energy the operator
has put into the teleoperator, ``W = sum(-f . v) h``, split into what flowed in (``E_in``) and out
(``E_out``); when this tick's force would make ``W`` negative the controller adds the damping
``alpha = -W / (h |v|^2)``, dissipating exactly the excess, so the port never gives the operator
more energy than it took (whatever the delay, loss or jitter behind it). The price is force
chatter where the controller acts, and a reflected force that fades when energy runs short. The
two-port form of Ryu & Preusche (2007), which credits the operator side with the energy the robot
side takes in from the object, would restore some of that force; it is not built.

Each end keeps its own state: the robot end's (:class:`RobotEnd`) lives in the robot side's bundle,
the operator end's (:class:`OperatorEnd`) in the operator side's, and nothing but packets passes
between them. This module holds what both ends share (the architectures' ids, their parameters,
each end's state); each end's steps live with its side. The robot side calls
:func:`mmtele.robot.baselines.robot_command` for the robot's target and
:func:`~mmtele.robot.baselines.robot_packet` for the packet back; the operator side calls
:func:`mmtele.operator.baselines.operator_command` to fill the command packet, and
:func:`~mmtele.operator.baselines.operator_render` /
:func:`~mmtele.operator.baselines.operator_account` for the rendered force and its port energies.
Each is a few dozen floating-point operations per tick; they are hand-written because no library
offers a streaming, allocation-free wave or TDPA port.
"""

from __future__ import annotations

from enum import IntEnum
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

ARCH_MMT = 0
ARCH_DFR = 1
ARCH_WAVE = 2
ARCH_TDPA = 3
ARCHITECTURES = {"mmt": ARCH_MMT, "dfr": ARCH_DFR, "wave": ARCH_WAVE, "tdpa": ARCH_TDPA}

EPS_V = 1e-6  # below this flow [m/s] a port's controller does not act (alpha would blow up)


class ArchParams(NamedTuple):
    """The baselines' design constants, in device units."""

    dfr_damping_hand: float  # damping injection at the handle [N s/m]
    dfr_damping_grip: float  # and at the gripper [N s/m]
    wave_b_hand: float  # wave impedance of the handle's channel [N s/m]
    wave_b_grip: float  # and of the gripper's [N s/m]
    reflect_alpha: float  # smoothing factor of the reflected forces' first-order low-pass
    grip_gain: float  # the gripper servo's gain [1/s], to command it a velocity
    wave_alpha: float  # smoothing factor of the arriving waves' first-order low-pass
    kp: float  # the robot's tracking stiffness [N/m] and damping [N s/m]: its controller's
    kd: float  # force is the wave robot side's effort
    wave_d_grip: float  # damping added to the gripper's effort at the robot side [N s/m]
    grip_force_scale: float  # robot N per device N (as RenderParams)
    hand_force_scale: float


class RobotEnd(IntEnum):
    """The robot end's state, one float array (what persists between its ticks)."""

    P_SD = 0  # wave: the robot side's integrated position command, 3
    W_SD = 3  # and width command
    V_SD = 4  # and velocity command, 3
    WDOT_SD = 7
    U_S = 8  # wave arriving at the robot side, low-passed (handle x, y, z, gripper)
    F_S = 12  # the robot side's efforts, kept for the next tick: hand (3), gripper [N]
    V_S = 16  # and measured flows: end-effector velocity (3), gripper rate [m/s]
    W_MEAS = 20  # the robot side's last measured width [m]
    P_MEAS = 21  # and end-effector position [m], 3
    N = 24


class OperatorEnd(IntEnum):
    """The operator end's state, one float array."""

    W_M = 0  # wave arriving at the operator side, low-passed, 4
    E_IN_M = 4  # TDPA: energy into the teleoperator at the device (hand, grip) [J]
    E_OUT_M = 6  # and out of it to the operator (hand, grip) [J]
    E_PC_M = 8  # dissipated by the passivity controller (hand, grip) [J]
    F_LP = 10  # the reflected forces after the operator side's low-pass: hand (3), finger
    N = 14


N_ROBOT_END = int(RobotEnd.N)
N_OPERATOR_END = int(OperatorEnd.N)


def robot_end_init(p0: NDArray[np.float64], w0: float) -> NDArray[np.float64]:
    """The robot end at rest with the robot at ``p0`` and the gripper at ``w0``."""
    s = np.zeros(N_ROBOT_END)
    s[RobotEnd.P_SD:RobotEnd.P_SD + 3] = p0
    s[RobotEnd.P_MEAS:RobotEnd.P_MEAS + 3] = p0
    s[RobotEnd.W_SD] = w0
    s[RobotEnd.W_MEAS] = w0
    return s


def operator_end_init() -> NDArray[np.float64]:
    """The operator end at rest."""
    return np.zeros(N_OPERATOR_END)
