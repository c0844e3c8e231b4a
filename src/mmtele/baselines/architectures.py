"""The classic bilateral architectures, as baselines for model-mediated teleoperation (MMT).

All three close the force loop across the network, on the same simulator, operator (a hand on the
device, :mod:`mmtele.backends.device`) and channel as MMT; only what crosses the channel and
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
(``master.dfr``). Any delay in the loop turns the reflected stiffness into an active element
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
``master.wave.filter``; its gain is at most 1, so it stays passive, and it stops the wave bouncing
between the ends at the Nyquist rate); the handle's effort is the robot's own tracking
controller's force, ``kp (p_s - p) + kd (v_s - v)``, solved with ``v_s`` at once (a spring-damper to
a passive arm), not the wrist sensor seen through its latency; the gripper is commanded as a
velocity source (``w_cmd = w + v_s / k_w`` through its servo), with the measured finger force as
its effort plus a damping ``d`` (``master.wave.grip_damping``): the measured force arrives a few
milliseconds late, and a stiffness ``k`` seen through a lag ``T`` has the impedance
``k e^{-sT} / s``, whose real part ``-k sin(wT) / w`` reaches ``-k T``; ``d >= k T`` (about 5 N s/m
for the 1.6 kN/m grip at the device and 3 ms) makes the port passive. A lost packet holds the last
wave. The impedances are
``master.wave.{hand,grip}_impedance``; a gripper impedance above the device's ``m / h`` (20 N s/m)
cannot be rendered. The price is the robot's own inertia and damping in what the operator feels,
and position drift between the two ends.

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
between them. The robot side (:mod:`mmtele.robot.side`) calls :func:`slave_command` for the
robot's target and :func:`slave_packet` for the packet back; the operator side
(:mod:`mmtele.operator.side`) calls :func:`master_command` to fill the command packet, and
:func:`master_render` / :func:`master_account` for the rendered force and its port energies.
Each is a few dozen floating-point operations per tick; they are hand-written because no library
offers a streaming, allocation-free wave or TDPA port.
"""

from __future__ import annotations

import math
from enum import IntEnum
from typing import NamedTuple

import numpy as np
from numba import njit
from numpy.typing import NDArray

from mmtele.backends.seam import DeviceState
from mmtele.channel.packets import CommandPacket, ForcePacket
from mmtele.operator.render import Render

ARCH_MMT = 0
ARCH_DFR = 1
ARCH_WAVE = 2
ARCH_TDPA = 3
ARCHITECTURES = {"mmt": ARCH_MMT, "dfr": ARCH_DFR, "wave": ARCH_WAVE, "tdpa": ARCH_TDPA}

_EPS_V = 1e-6  # below this flow [m/s] a port's controller does not act (alpha would blow up)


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
    kd: float  # force is the wave slave's effort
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


@njit(cache=True)
def master_command(arch: int, st: NDArray[np.float64], dev: NDArray[np.float64],
                   ap: ArchParams, cmd: NDArray[np.float64]) -> None:
    """Fill the architecture's fields of the command packet ``cmd`` (the pose and grip are
    already in): for wave variables, the waves."""
    if arch == ARCH_WAVE:
        for i in range(4):
            b = ap.wave_b_hand if i < 3 else ap.wave_b_grip
            v = dev[DeviceState.V + i] if i < 3 else dev[DeviceState.WDOT]
            cmd[CommandPacket.WAVE + i] = math.sqrt(2.0 * b) * v + st[OperatorEnd.W_M + i]


@njit(cache=True)
def slave_command(arch: int, st: NDArray[np.float64], held: NDArray[np.float64],
                  ap: ArchParams, h: float, p_out: NDArray[np.float64],
                  v_out: NDArray[np.float64]) -> float:
    """The robot's command this tick from the newest command packet ``held``: the pose into
    ``p_out``, ``v_out`` (3,), the width returned.

    MMT, direct force reflection and TDPA follow the packet; wave variables integrate the
    velocity the waves command."""
    if arch == ARCH_WAVE:
        for i in range(4):  # the arriving waves, low-passed (a passive filter: |H| <= 1)
            st[RobotEnd.U_S + i] += ap.wave_alpha * (held[CommandPacket.WAVE + i]
                                                 - st[RobotEnd.U_S + i])
        for i in range(4):
            b = ap.wave_b_hand if i < 3 else ap.wave_b_grip
            scale = ap.hand_force_scale if i < 3 else ap.grip_force_scale
            ub = math.sqrt(2.0 * b) * st[RobotEnd.U_S + i]
            if i < 3:
                # the effort is the tracking controller's force, kp (p_sd - p) + kd (v - v_meas)
                # (a passive coupling to the arm), solved with v = (sqrt(2b) u - F_s) / b at once
                v = (ub - (ap.kp * (st[RobotEnd.P_SD + i] - st[RobotEnd.P_MEAS + i])
                           - ap.kd * st[RobotEnd.V_S + i]) / scale) / (b + ap.kd / scale)
                st[RobotEnd.F_S + i] = (ub - b * v) * scale
                st[RobotEnd.V_SD + i] = v
                st[RobotEnd.P_SD + i] += h * v
                p_out[i] = st[RobotEnd.P_SD + i]
                v_out[i] = v
            else:  # the measured finger force, with the damping that makes the port passive
                v = (ub - st[RobotEnd.F_S + i] / scale) / (b + ap.wave_d_grip)
                # the gripper is a velocity source, as the waves assume: its servo
                # (dw/dt = k_w (w_cmd - w)) is commanded w_cmd = w + v / k_w from the measured
                # width, so it moves at v with no lag and no command running away from it
                st[RobotEnd.WDOT_SD] = v
                if st[RobotEnd.W_MEAS] > 0.0:
                    st[RobotEnd.W_SD] = st[RobotEnd.W_MEAS] + v / ap.grip_gain
                else:
                    st[RobotEnd.W_SD] += h * v
        return st[RobotEnd.W_SD]
    for i in range(3):
        p_out[i] = held[CommandPacket.P + i]
        v_out[i] = held[CommandPacket.V + i]
    return held[CommandPacket.W]


@njit(cache=True)
def slave_packet(arch: int, st: NDArray[np.float64], f1: float, f_wrist: NDArray[np.float64],
                 p_ee: NDArray[np.float64], v_ee: NDArray[np.float64], w: float, wdot: float,
                 ap: ArchParams, pkt: NDArray[np.float64]) -> None:
    """Keep the robot side's clean measured efforts ``f1``, ``f_wrist`` [N], pose ``p_ee``,
    ``w`` [m] and flows ``v_ee``, ``wdot`` [m/s] for the next tick and fill the force packet
    ``pkt`` (sequence number and stamp are the caller's): the measured forces and the waves."""
    for i in range(3):
        if arch != ARCH_WAVE:  # the wave slave's effort is its controller's (slave_command)
            st[RobotEnd.F_S + i] = f_wrist[i]
        st[RobotEnd.V_S + i] = v_ee[i]
        st[RobotEnd.P_MEAS + i] = p_ee[i]
    st[RobotEnd.F_S + 3] = -f1  # the robot pushes the object closed: -F1 along +w
    st[RobotEnd.V_S + 3] = wdot
    st[RobotEnd.W_MEAS] = w
    pkt[ForcePacket.F_FINGER] = f1
    for i in range(3):
        pkt[ForcePacket.F_WRIST + i] = f_wrist[i]
    if arch == ARCH_WAVE:
        for i in range(4):
            b = ap.wave_b_hand if i < 3 else ap.wave_b_grip
            scale = ap.hand_force_scale if i < 3 else ap.grip_force_scale
            F = st[RobotEnd.F_S + i] / scale
            if i == 3:
                F += ap.wave_d_grip * st[RobotEnd.WDOT_SD]
            pkt[ForcePacket.WAVE + i] = math.sqrt(2.0 / b) * F - st[RobotEnd.U_S + i]


@njit(cache=True)
def master_render(arch: int, st: NDArray[np.float64], dev: NDArray[np.float64],
                  rx: NDArray[np.float64], have: bool, ap: ArchParams, h: float,
                  out: NDArray[np.float64]) -> None:
    """The operator side's raw forces (``Render.F_FINGER_RAW``, ``Render.F_HAND_RAW``) from the
    newest force packet ``rx``; the caller clamps them to the device."""
    for i in range(out.shape[0]):
        out[i] = 0.0
    if not have:
        return
    if arch == ARCH_WAVE:
        for i in range(4):
            st[OperatorEnd.W_M + i] += ap.wave_alpha * (rx[ForcePacket.WAVE + i]
                                                        - st[OperatorEnd.W_M + i])
        for i in range(4):
            b = ap.wave_b_hand if i < 3 else ap.wave_b_grip
            v = dev[DeviceState.V + i] if i < 3 else dev[DeviceState.WDOT]
            F_m = b * v + math.sqrt(2.0 * b) * st[OperatorEnd.W_M + i]
            if i < 3:
                out[Render.F_HAND_RAW + i] = -F_m
            else:
                out[Render.F_FINGER_RAW] = -F_m
        return
    # direct force reflection, the core of TDPA too: the measured forces, low-passed
    a = ap.reflect_alpha
    st[OperatorEnd.F_LP + 3] += a * (rx[ForcePacket.F_FINGER] / ap.grip_force_scale
                                     - st[OperatorEnd.F_LP + 3])
    out[Render.F_FINGER_RAW] = st[OperatorEnd.F_LP + 3]
    for i in range(3):
        st[OperatorEnd.F_LP + i] += a * (-rx[ForcePacket.F_WRIST + i] / ap.hand_force_scale
                                  - st[OperatorEnd.F_LP + i])
        out[Render.F_HAND_RAW + i] = st[OperatorEnd.F_LP + i]
    if arch == ARCH_DFR:
        out[Render.F_FINGER_RAW] -= ap.dfr_damping_grip * dev[DeviceState.WDOT]
        for i in range(3):
            out[Render.F_HAND_RAW + i] -= ap.dfr_damping_hand * dev[DeviceState.V + i]
    elif arch == ARCH_TDPA:
        for j in range(2):
            n = 3 if j == 0 else 1
            pw = 0.0  # power the operator puts in: -f . v
            v2 = 0.0
            for i in range(n):
                f = out[Render.F_HAND_RAW + i] if j == 0 else out[Render.F_FINGER_RAW]
                v = dev[DeviceState.V + i] if j == 0 else dev[DeviceState.WDOT]
                pw -= f * v
                v2 += v * v
            e_out = st[OperatorEnd.E_OUT_M + j] + (-pw * h if pw < 0.0 else 0.0)
            e_in = st[OperatorEnd.E_IN_M + j] + (pw * h if pw > 0.0 else 0.0)
            W = e_in - e_out
            if W < 0.0 and v2 > _EPS_V * _EPS_V:
                alpha = -W / (h * v2)
                for i in range(n):
                    if j == 0:
                        out[Render.F_HAND_RAW + i] -= alpha * dev[DeviceState.V + i]
                    else:
                        out[Render.F_FINGER_RAW] -= alpha * dev[DeviceState.WDOT]
                st[OperatorEnd.E_PC_M + j] -= W


@njit(cache=True)
def _book(st: NDArray[np.float64], port: int, pw: float, h: float) -> None:
    """One tick's power ``pw`` [W] the operator puts into ``port``, split into in and out."""
    if pw > 0.0:
        st[OperatorEnd.E_IN_M + port] += pw * h
    else:
        st[OperatorEnd.E_OUT_M + port] -= pw * h


@njit(cache=True)
def master_account(st: NDArray[np.float64], dev: NDArray[np.float64],
                   f_hand: NDArray[np.float64], f_finger: float, h: float) -> None:
    """Book the operator side's port energies with the forces actually rendered (after the
    device's clamp and the fade)."""
    pw = 0.0
    for i in range(3):
        pw -= f_hand[i] * dev[DeviceState.V + i]
    _book(st, 0, pw, h)
    _book(st, 1, -f_finger * dev[DeviceState.WDOT], h)
