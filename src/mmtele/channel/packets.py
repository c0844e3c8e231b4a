"""The packets that cross the network: fixed layouts of floats, one row each.

A packet starts with its sequence number and its sender's timestamp [s]. Operator to robot: a
:class:`CommandPacket` (pose and grip, like a PoseStamped + TwistStamped + width); robot to
operator: a :class:`ParamPacket` (both sub-models and which contact model the flexible one is, how
far to trust each parameter, the geometry)
under model-mediated teleoperation, or a :class:`ForcePacket` (the measured forces, and what the
classic architectures of :mod:`mmtele.baselines.architectures` add) under the baselines.
"""

from __future__ import annotations

from enum import IntEnum

KIND_COMMAND = 1
KIND_PARAMS = 2
KIND_FORCES = 3
"""Each packet's kind, as the wire and the receivers name it."""


class CommandPacket(IntEnum):
    """Operator-to-robot command: pose and grip, like a PoseStamped + TwistStamped + width."""

    SEQ = 0
    STAMP = 1  # sender time [s]
    P = 2  # commanded position [m], 3 entries
    V = 5  # commanded velocity [m/s], 3 entries
    W = 8  # commanded gripper width [m]
    WDOT = 9  # its rate [m/s]
    WAVE = 10  # wave variables' forward waves u (handle x, y, z, gripper) [sqrt(W)], 4 entries
    GAIN = 14  # the operator side's fade gain as it sends [-]: 1 rendering in full, 0 faded
    N_FIELDS = 15


class ParamPacket(IntEnum):
    """Robot-to-operator parameter packet: both sub-models, how far to trust each parameter
    (standard deviation and identifiability bits), the geometry."""

    SEQ = 0
    STAMP = 1  # time of the estimate [s]
    K = 2  # stiffness [N/m^n]
    B = 3  # damping [N s/m^(n+1)]
    N_EXP = 4  # Hunt-Crossley exponent [-]
    W0 = 5  # undeformed object width [m]
    M = 6  # mass [kg] per world axis, 3 entries (equal when one mass is estimated)
    STD_K = 9  # standard deviations of the estimates (NaN: not assessed)
    STD_B = 10
    STD_N = 11
    STD_M = 12
    FLAGS_FLEX = 13  # identifiable bits: K, B, n, w0 (-1: not assessed)
    FLAGS_INERT = 14  # identifiable bits: m, b_x, b_y, b_z (-1: not assessed)
    CONTACT = 15  # the contact model K, B, n belong to (mmtele.models.contact)
    K_R = 16  # the relaxing contact's branch stiffness [N/m] (NaN: the model has none)
    TAU_R = 17  # and its time constant [s]
    N_FIELDS = 18


class ForcePacket(IntEnum):
    """Robot-to-operator packet of the classic architectures: the measured forces and, for wave
    variables, the returning waves."""

    SEQ = 0
    STAMP = 1  # time of the measurement [s]
    F_FINGER = 2  # finger-1 force [N]
    F_WRIST = 3  # wrist force [N], 3 entries
    WAVE = 6  # returning waves w (handle x, y, z, gripper) [sqrt(W)], 4 entries
    N_FIELDS = 10
