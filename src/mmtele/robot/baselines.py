"""The robot end of the classic bilateral architectures (:mod:`mmtele.baselines.architectures`
says what each is): the robot's target from the operator's packet, and the packet back."""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

from mmtele.baselines.architectures import (
    ARCH_WAVE,
    ArchParams,
    RobotEnd,
)
from mmtele.channel.packets import CommandPacket, ForcePacket


@njit(cache=True)
def robot_command(arch: int, st: NDArray[np.float64], held: NDArray[np.float64],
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
def robot_packet(arch: int, st: NDArray[np.float64], f1: float, f_wrist: NDArray[np.float64],
                 p_ee: NDArray[np.float64], v_ee: NDArray[np.float64], w: float, wdot: float,
                 ap: ArchParams, pkt: NDArray[np.float64]) -> None:
    """Keep the robot side's clean measured efforts ``f1``, ``f_wrist`` [N], pose ``p_ee``,
    ``w`` [m] and flows ``v_ee``, ``wdot`` [m/s] for the next tick and fill the force packet
    ``pkt`` (sequence number and stamp are the caller's): the measured forces and the waves."""
    for i in range(3):
        if arch != ARCH_WAVE:  # the wave robot side's effort is its controller's (robot_command)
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


__all__ = ["robot_command", "robot_packet"]
