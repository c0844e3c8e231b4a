"""The operator end of the classic bilateral architectures (:mod:`mmtele.baselines.architectures`
says what each is): the command packet's waves, the rendered force from the robot's packet, and
the operator side's port energies."""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

from mmtele.baselines.architectures import (
    ARCH_DFR,
    ARCH_TDPA,
    ARCH_WAVE,
    EPS_V,
    ArchParams,
    OperatorEnd,
)
from mmtele.channel.packets import CommandPacket, ForcePacket
from mmtele.operator.render import Render
from mmtele.seam import DeviceState


@njit(cache=True)
def operator_command(arch: int, st: NDArray[np.float64], dev: NDArray[np.float64],
                   ap: ArchParams, cmd: NDArray[np.float64]) -> None:
    """Fill the architecture's fields of the command packet ``cmd`` (the pose and grip are
    already in): for wave variables, the waves."""
    if arch == ARCH_WAVE:
        for i in range(4):
            b = ap.wave_b_hand if i < 3 else ap.wave_b_grip
            v = dev[DeviceState.V + i] if i < 3 else dev[DeviceState.WDOT]
            cmd[CommandPacket.WAVE + i] = math.sqrt(2.0 * b) * v + st[OperatorEnd.W_M + i]


@njit(cache=True)
def operator_render(arch: int, st: NDArray[np.float64], dev: NDArray[np.float64],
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
            if W < 0.0 and v2 > EPS_V * EPS_V:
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
def operator_account(st: NDArray[np.float64], dev: NDArray[np.float64],
                   f_hand: NDArray[np.float64], f_finger: float, h: float) -> None:
    """Book the operator side's port energies with the forces actually rendered (after the
    device's clamp and the fade)."""
    pw = 0.0
    for i in range(3):
        pw -= f_hand[i] * dev[DeviceState.V + i]
    _book(st, 0, pw, h)
    _book(st, 1, -f_finger * dev[DeviceState.WDOT], h)


__all__ = ["operator_account", "operator_command", "operator_render"]
