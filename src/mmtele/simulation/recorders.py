"""What each block writes into a record row (the columns of :mod:`mmtele.record`).

One writer per block, so the simulation, a live side and an offline replay write the same
columns from the same state: :func:`record_robot_side` (the robot side's processing),
:func:`record_sim_robot` (the simulated robot's truth), :func:`record_operator_side` (what
arrived and what was rendered), :func:`record_sim_device` (the operator's intent and the
device), :func:`record_sequences` (the link's sequence numbers). Every path records a side's
tick through one writer, :func:`record_robot_tick` or :func:`record_operator_tick`, and its
backend's truth beside it.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

from mmtele.backends.sim_device import SimDevice, script_row
from mmtele.backends.sim_robot import SimRobot
from mmtele.baselines.architectures import OperatorEnd
from mmtele.channel.packets import ParamPacket
from mmtele.operator.render import Render
from mmtele.operator.side import OperatorSide
from mmtele.physics.plant import Truth
from mmtele.record import Col
from mmtele.robot.processing import RobotOut
from mmtele.seam import S_F1, S_F_WRIST, S_P, S_V, S_W, DeviceState, RobotCommand


@njit(cache=True)
def record_robot_side(rec: NDArray[np.float64], k: int, y_meas: NDArray[np.float64],
                      ro: NDArray[np.float64]) -> None:
    """Row ``k``'s robot-side columns: the sensor samples the robot side read (N_SENSOR,) and
    what its filters and estimators made of them (also what an offline replay writes,
    :mod:`mmtele.replay.replayer`)."""
    for i in range(3):
        rec[k, Col.P_EE_X_MEAS + i] = y_meas[S_P + i]
        rec[k, Col.V_EE_X_MEAS + i] = y_meas[S_V + i]
        rec[k, Col.F_WRIST_X_MEAS + i] = y_meas[S_F_WRIST + i]
        rec[k, Col.A_EE_X_FILT + i] = ro[RobotOut.A_FILT + i]
        rec[k, Col.F_WRIST_X_FILT + i] = ro[RobotOut.F_WRIST_FILT + i]
        rec[k, Col.F_WRIST_X_HAT + i] = ro[RobotOut.F_WRIST_HAT + i]
        rec[k, Col.M_X_HAT + i] = ro[RobotOut.M + i]
        rec[k, Col.B_WRIST_X_HAT + i] = ro[RobotOut.BIAS + i]
    rec[k, Col.F1_MEAS] = y_meas[S_F1]
    rec[k, Col.W_MEAS] = y_meas[S_W]
    rec[k, Col.F1_FILT] = ro[RobotOut.F1_FILT]
    rec[k, Col.W_FILT] = ro[RobotOut.W_FILT]
    rec[k, Col.X_FILT] = ro[RobotOut.X_PEN]
    rec[k, Col.XDOT_FILT] = ro[RobotOut.XDOT_PEN]
    rec[k, Col.F1_HAT] = ro[RobotOut.F1_HAT]
    rec[k, Col.K_HAT] = ro[RobotOut.K]
    rec[k, Col.B_HAT] = ro[RobotOut.B]
    rec[k, Col.N_HAT] = ro[RobotOut.N_EXP]
    rec[k, Col.W0_HAT] = ro[RobotOut.W0]
    rec[k, Col.W0_STD_HAT] = ro[RobotOut.STD_W0]
    rec[k, Col.K_STD_HAT] = ro[RobotOut.STD_K]
    rec[k, Col.B_STD_HAT] = ro[RobotOut.STD_B]
    rec[k, Col.N_STD_HAT] = ro[RobotOut.STD_N]
    rec[k, Col.M_STD_HAT] = ro[RobotOut.STD_M]
    rec[k, Col.FLEX_FLAGS_HAT] = ro[RobotOut.FLEX_FLAGS]
    rec[k, Col.INERT_FLAGS_HAT] = ro[RobotOut.INERT_FLAGS]
    rec[k, Col.K_RELAX_HAT] = ro[RobotOut.K_R]
    rec[k, Col.TAU_RELAX_HAT] = ro[RobotOut.TAU_R]
    rec[k, Col.K_RELAX_STD_HAT] = ro[RobotOut.STD_K_R]
    rec[k, Col.TAU_RELAX_STD_HAT] = ro[RobotOut.STD_TAU_R]
    rec[k, Col.MODEL_HAT] = ro[RobotOut.MODEL]
    rec[k, Col.EVIDENCE_HC_HAT] = ro[RobotOut.EVIDENCE]
    rec[k, Col.EVIDENCE_KV_HAT] = ro[RobotOut.EVIDENCE + 1]
    rec[k, Col.EVIDENCE_RELAX_HAT] = ro[RobotOut.EVIDENCE + 2]


@njit(cache=True)
def record_command(rec: NDArray[np.float64], k: int, cmd: NDArray[np.float64]) -> None:
    """Row ``k``'s target the robot followed (``cmd``, RobotCommand), for any robot backend."""
    for i in range(3):
        rec[k, Col.P_CMD_X_RX + i] = cmd[RobotCommand.P + i]
    rec[k, Col.W_CMD_RX] = cmd[RobotCommand.W]


@njit(cache=True)
def record_device_state(rec: NDArray[np.float64], k: int, ds: NDArray[np.float64]) -> None:
    """Row ``k``'s device state as the operator side read it (DeviceState), for any device
    backend."""
    for i in range(3):
        rec[k, Col.P_HAND_X_DEV + i] = ds[DeviceState.P + i]
        rec[k, Col.V_HAND_X_DEV + i] = ds[DeviceState.V + i]
        rec[k, Col.A_HAND_X_DEV + i] = ds[DeviceState.A + i]
    rec[k, Col.W_GRIP_DEV] = ds[DeviceState.W]
    rec[k, Col.WDOT_GRIP_DEV] = ds[DeviceState.WDOT]


@njit(cache=True)
def record_sim_robot(rec: NDArray[np.float64], k: int, be: SimRobot) -> None:
    """Row ``k``'s simulator truth."""
    u, truth, pp = be.u, be.truth, be.pp
    rec[k, Col.W_TRUE] = u[S_W]
    for i in range(3):
        rec[k, Col.P_EE_X_TRUE + i] = u[S_P + i]
        rec[k, Col.V_EE_X_TRUE + i] = u[S_V + i]
        rec[k, Col.A_EE_X_TRUE + i] = truth[Truth.A_EE + i]
        rec[k, Col.A_OBJ_X_TRUE + i] = truth[Truth.A_O + i]
        rec[k, Col.F_WRIST_X_TRUE + i] = truth[Truth.F_WRIST + i]
    rec[k, Col.S_TRUE] = truth[Truth.S]
    rec[k, Col.X1_TRUE] = truth[Truth.X1]
    rec[k, Col.X2_TRUE] = truth[Truth.X2]
    rec[k, Col.X1DOT_TRUE] = truth[Truth.X1DOT]
    rec[k, Col.F1_TRUE] = truth[Truth.F1]
    rec[k, Col.F2_TRUE] = truth[Truth.F2]
    rec[k, Col.SLIP_TRUE] = truth[Truth.SLIP]
    rec[k, Col.F1_RELAX_TRUE] = truth[Truth.F1_RELAX]
    rec[k, Col.K_TRUE] = pp.K
    rec[k, Col.B_TRUE] = pp.B
    rec[k, Col.N_TRUE] = pp.n


@njit(cache=True)
def record_sequences(rec: NDArray[np.float64], k: int, cmd_tx: float, cmd_rx: float,
                     param_tx: float, param_rx: float) -> None:
    """Row ``k``'s link sequence numbers (NaN: none): the command sent and the one followed, the
    parameter packet sent and the one rendered from. A live side writes its own two (NaN skips
    a column)."""
    if not math.isnan(cmd_tx):
        rec[k, Col.SEQ_CMD_TX] = cmd_tx
    if not math.isnan(cmd_rx):
        rec[k, Col.SEQ_CMD_RX] = cmd_rx
    if not math.isnan(param_tx):
        rec[k, Col.SEQ_PARAM_TX] = param_tx
    if not math.isnan(param_rx):
        rec[k, Col.SEQ_PARAM_RX] = param_rx


@njit(cache=True)
def record_operator_side(rec: NDArray[np.float64], k: int, op: OperatorSide, age: float,
                         gain: float) -> None:
    """Row ``k``'s operator-side columns: what arrived (``age`` [s] old), what it rendered with
    the fade's ``gain``, the ports' energies."""
    params, rend, nan = op.params, op.rend, np.nan
    have = op.have[0] == 1
    for i in range(3):
        rec[k, Col.M_X_RX + i] = params[ParamPacket.M + i] if have else nan
        rec[k, Col.F_HAND_X_RENDER + i] = rend[Render.F_HAND + i]
        rec[k, Col.F_HAND_X_RAW + i] = rend[Render.F_HAND_RAW + i]
    rec[k, Col.K_RX] = params[ParamPacket.K] if have else nan
    rec[k, Col.B_RX] = params[ParamPacket.B] if have else nan
    rec[k, Col.N_RX] = params[ParamPacket.N_EXP] if have else nan
    rec[k, Col.K_RELAX_RX] = params[ParamPacket.K_R] if have else nan
    rec[k, Col.TAU_RELAX_RX] = params[ParamPacket.TAU_R] if have else nan
    rec[k, Col.PARAM_AGE_RX] = age if have else nan
    rec[k, Col.FLEX_FLAGS_RX] = params[ParamPacket.FLAGS_FLEX] if have else nan
    rec[k, Col.INERT_FLAGS_RX] = params[ParamPacket.FLAGS_INERT] if have else nan
    rec[k, Col.F_FINGER_RENDER] = rend[Render.F_FINGER]
    rec[k, Col.FADE_GAIN_RENDER] = gain
    rec[k, Col.E_HAND_PO] = op.po_energy[0]
    rec[k, Col.E_FINGER_PO] = op.po_energy[1]
    rec[k, Col.F_FINGER_RAW] = rend[Render.F_FINGER_RAW]
    rec[k, Col.E_PC_RENDER] = op.end[OperatorEnd.E_PC_M] + op.end[OperatorEnd.E_PC_M + 1]


@njit(cache=True)
def record_sim_device(rec: NDArray[np.float64], k: int, tick: int, dev: SimDevice) -> None:
    """Row ``k``'s operator intent (the script's sample for ``tick``) and the device's state
    after the tick."""
    sp, ds = dev.script, dev.state
    j = script_row(sp, tick)
    for i in range(3):
        rec[k, Col.P_CMD_X_TX + i] = sp.p[j, i]
        rec[k, Col.A_HAND_X_DEV + i] = ds[DeviceState.A + i]
        rec[k, Col.P_HAND_X_DEV + i] = ds[DeviceState.P + i]
        rec[k, Col.V_HAND_X_DEV + i] = ds[DeviceState.V + i]
    rec[k, Col.W_CMD_TX] = sp.w[j]
    rec[k, Col.W_GRIP_DEV] = ds[DeviceState.W]
    rec[k, Col.WDOT_GRIP_DEV] = ds[DeviceState.WDOT]


# The two tick writers are inlined into their callers (numba's IR inlining), so that the fused
# loop writes its row as it did when it called the block writers one by one. Measured on paper,
# best of seven alternating runs: called, the fused loop ran 14 % slower than with the block
# writers; inlined, 7 % (run to run the figures vary by 15 % on a shared machine).
@njit(cache=True, inline="always")
def record_robot_tick(rec: NDArray[np.float64], k: int, y: NDArray[np.float64],
                      ro: NDArray[np.float64], cmd: NDArray[np.float64], cmd_rx: float,
                      param_tx: float) -> None:
    """Row ``k``'s robot side, as every path records it: its processing of the samples ``y``
    (``ro``), the target it followed (``cmd``), the command it follows and the packet it sent
    by number (NaN: none)."""
    record_robot_side(rec, k, y, ro)
    record_command(rec, k, cmd)
    record_sequences(rec, k, math.nan, cmd_rx, param_tx, math.nan)


@njit(cache=True, inline="always")
def record_operator_tick(rec: NDArray[np.float64], k: int, op: OperatorSide, age: float,
                         gain: float, cmd_tx: float, param_rx: float) -> None:
    """Row ``k``'s operator side, as every path records it: what arrived and what it rendered
    (:func:`record_operator_side`), the command it sent and the packet it renders from by number
    (NaN: none)."""
    record_operator_side(rec, k, op, age, gain)
    record_sequences(rec, k, cmd_tx, math.nan, math.nan, param_rx)
