"""The columns of a run's time series: every true signal beside the measured one.

One row per tick. Names follow the physics and end with their role: ``_true`` (simulator truth),
``_meas`` (sensor output), ``_filt`` (after the robot side's filters), ``_hat`` (estimates and
predictions), ``_rx`` (what the operator side has received), ``_render`` (forces on the device),
``_dev`` (the haptic device's own state). Columns renamed since an earlier release are in
:data:`RENAMED`; the readers give an older run's columns their new names.
Units are SI; the table in :data:`UNITS` gives each column's.
"""

from __future__ import annotations

from enum import IntEnum

_AXES = ("x", "y", "z")


def _expand(spec: list[tuple[str, int, str]]) -> tuple[list[str], list[str]]:
    names, units = [], []
    for name, width, unit in spec:
        if width == 1:
            names.append(name)
            units.append(unit)
        else:
            base, _, role = name.rpartition("_")
            for ax in _AXES[:width]:
                names.append(f"{base}_{ax}_{role}")
                units.append(unit)
    return names, units


#: an older release's column name -> its name now (the master/slave rename: ``_master`` was no role)
RENAMED: dict[str, str] = {
    **{f"{b}_master": f"{b}_dev" for b in ("w_grip", "wdot_grip", *(f"{q}_hand_{ax}" for q in "apv"
                                                                   for ax in _AXES))},
    "E_pc_master": "E_pc_render",
}

_SPEC: list[tuple[str, int, str]] = [
    ("t", 1, "s"),
    ("p_cmd_tx", 3, "m"),  # operator's command as sent
    ("w_cmd_tx", 1, "m"),
    ("p_cmd_rx", 3, "m"),  # the target the robot side follows (after its reference limiter)
    ("w_cmd_rx", 1, "m"),
    ("p_ee_true", 3, "m"),
    ("v_ee_true", 3, "m/s"),
    ("a_ee_true", 3, "m/s^2"),
    ("a_obj_true", 3, "m/s^2"),
    ("w_true", 1, "m"),
    ("s_true", 1, "m"),
    ("x1_true", 1, "m"),
    ("x2_true", 1, "m"),
    ("x1dot_true", 1, "m/s"),
    ("F1_true", 1, "N"),
    ("F2_true", 1, "N"),
    ("f_wrist_true", 3, "N"),
    ("slip_true", 1, "-"),
    ("F1_meas", 1, "N"),
    ("w_meas", 1, "m"),
    ("p_ee_meas", 3, "m"),
    ("v_ee_meas", 3, "m/s"),
    ("f_wrist_meas", 3, "N"),
    ("F1_filt", 1, "N"),
    ("w_filt", 1, "m"),
    ("a_ee_filt", 3, "m/s^2"),
    ("f_wrist_filt", 3, "N"),
    ("x_filt", 1, "m"),  # penetration the flexible estimator uses
    ("xdot_filt", 1, "m/s"),
    ("K_true", 1, "N/m^n"),  # the object's parameters, which may step mid-run
    ("B_true", 1, "N s/m^(n+1)"),
    ("n_true", 1, "-"),
    ("K_hat", 1, "N/m^n"),
    ("B_hat", 1, "N s/m^(n+1)"),
    ("n_hat", 1, "-"),
    ("F1_hat", 1, "N"),  # a-priori prediction of the finger force
    ("m_hat", 3, "kg"),
    ("f_wrist_hat", 3, "N"),  # a-priori prediction of the wrist force
    ("b_wrist_hat", 3, "N"),  # estimated wrist-force bias
    ("w0_hat", 1, "m"),  # object width the flexible estimator uses
    ("K_std_hat", 1, "N/m^n"),  # standard deviations from the window's information
    ("B_std_hat", 1, "N s/m^(n+1)"),
    ("n_std_hat", 1, "-"),
    ("m_std_hat", 1, "kg"),
    ("flex_flags_hat", 1, "-"),  # identifiable bits K, B, n, w0 (-1: not assessed)
    ("inert_flags_hat", 1, "-"),  # identifiable bits m, b_x, b_y, b_z
    ("K_rx", 1, "N/m^n"),
    ("B_rx", 1, "N s/m^(n+1)"),
    ("n_rx", 1, "-"),
    ("m_rx", 3, "kg"),
    ("flex_flags_rx", 1, "-"),
    ("inert_flags_rx", 1, "-"),
    ("param_age_rx", 1, "s"),  # age of the parameters the operator side renders with
    ("F_finger_render", 1, "N"),
    ("f_hand_render", 3, "N"),
    ("fade_gain_render", 1, "-"),  # the link-loss fade applied to both forces
    ("E_hand_po", 1, "J"),  # passivity observer: energy out of the handle port
    ("E_finger_po", 1, "J"),  # and out of the gripper port
    ("F_finger_raw", 1, "N"),  # before the device clamp
    ("f_hand_raw", 3, "N"),
    ("w_grip_dev", 1, "m"),  # the device grip, as a commanded width
    ("a_hand_dev", 3, "m/s^2"),  # the device handle acceleration
    ("p_hand_dev", 3, "m"),  # the device handle position
    ("v_hand_dev", 3, "m/s"),
    ("wdot_grip_dev", 1, "m/s"),  # the device grip's rate
    ("E_pc_render", 1, "J"),  # energy the operator side's passivity controller dissipated (TDPA)
    # the link's sequence numbers (NaN: none)
    ("seq_cmd_tx", 1, "-"),  # the command the operator side sent this tick
    ("seq_cmd_rx", 1, "-"),  # the command the robot side follows
    ("seq_param_tx", 1, "-"),  # the parameter (or force) packet the robot side sent this tick
    ("seq_param_rx", 1, "-"),  # the packet the operator side renders from
    ("w0_std_hat", 1, "m"),  # the estimated width's standard deviation (NaN: width not estimated)
    ("F1_relax_true", 1, "N"),  # finger 1's relaxing branches' force (0: the object does not relax)
    ("k_relax_hat", 1, "N/m"),  # the relaxing branch's estimated stiffness (NaN: no branch)
    ("tau_relax_hat", 1, "s"),  # and time constant
    ("k_relax_std_hat", 1, "N/m"),
    ("tau_relax_std_hat", 1, "s"),
    ("model_hat", 1, "-"),  # the contact model the flexible parameters belong to
    ("evidence_hc_hat", 1, "-"),  # select: each class's share of the last stretch it predicted
    ("evidence_kv_hat", 1, "-"),
    ("evidence_relax_hat", 1, "-"),
    ("k_relax_rx", 1, "N/m"),  # the relaxing branch the operator side renders with (NaN: none)
    ("tau_relax_rx", 1, "s"),
]

COLUMNS, _UNITS = _expand(_SPEC)
UNITS: dict[str, str] = dict(zip(COLUMNS, _UNITS, strict=True))

MEANING: dict[str, str] = {
    "t": "the tick's time from the run's start",
    "p_cmd_tx": "the end-effector position the operator side commands, as sent",
    "w_cmd_tx": "the gripper width the operator side commands, as sent",
    "p_cmd_rx": "the target the robot side follows (after its reference limiter)",
    "w_cmd_rx": "the gripper width the robot side follows",
    "p_ee_true": "the end effector's true position (world frame)",
    "v_ee_true": "its true velocity",
    "a_ee_true": "its true acceleration",
    "a_obj_true": "the object's true acceleration",
    "w_true": "the gripper's true width",
    "s_true": "the object's shift along the closing axis",
    "x1_true": "finger 1's true penetration into the object",
    "x2_true": "finger 2's true penetration",
    "x1dot_true": "finger 1's penetration rate",
    "F1_true": "finger 1's true normal force on the object",
    "F2_true": "finger 2's true normal force",
    "f_wrist_true": "the hand's true force on the object, m (a - g)",
    "slip_true": "1 while the object slips across the closing axis, else 0",
    "F1_meas": "finger 1's force as its sensor reads it",
    "w_meas": "the gripper's width as measured",
    "p_ee_meas": "the end-effector position as measured",
    "v_ee_meas": "its velocity as measured",
    "f_wrist_meas": "the wrist force as its sensor reads it (the force on the object)",
    "F1_filt": "finger 1's force after the robot side's low-pass",
    "w_filt": "the width after the low-pass",
    "a_ee_filt": "the end-effector acceleration the robot side differentiates and filters",
    "f_wrist_filt": "the wrist force after the low-pass",
    "x_filt": "the penetration the flexible estimator uses, (w0 - w) / 2",
    "xdot_filt": "its rate",
    "K_true": "the object's stiffness (on another engine: its windowed reference fit)",
    "B_true": "the object's damping",
    "n_true": "the object's Hunt-Crossley exponent",
    "K_hat": "the estimated stiffness",
    "B_hat": "the estimated damping",
    "n_hat": "the estimated exponent",
    "F1_hat": "the flexible model's a-priori prediction of the finger force",
    "m_hat": "the estimated mass, per axis",
    "f_wrist_hat": "the inertial model's a-priori prediction of the wrist force",
    "b_wrist_hat": "the estimated wrist-force bias",
    "w0_hat": "the object width the flexible estimator uses",
    "K_std_hat": "the stiffness's standard deviation, from the estimator's information",
    "B_std_hat": "the damping's standard deviation",
    "n_std_hat": "the exponent's standard deviation",
    "m_std_hat": "the mass's standard deviation",
    "flex_flags_hat": "bits set where K, B, n, w0 are identifiable (-1: not assessed)",
    "inert_flags_hat": "bits set where m, b_x, b_y, b_z are identifiable",
    "K_rx": "the stiffness the operator side renders with",
    "B_rx": "the damping it renders with",
    "n_rx": "the exponent it renders with",
    "m_rx": "the mass it renders with, per axis",
    "flex_flags_rx": "the flexible flags it received",
    "inert_flags_rx": "the inertial flags it received",
    "param_age_rx": "the age of the parameters the operator side renders with",
    "F_finger_render": "the force rendered on the device's gripper",
    "f_hand_render": "the force rendered on the device's handle",
    "fade_gain_render": "the link-loss fade applied to both forces (1: none)",
    "E_hand_po": "the passivity observer's energy out of the handle port",
    "E_finger_po": "its energy out of the gripper port",
    "F_finger_raw": "the gripper force before the device's clamp and slew limit",
    "f_hand_raw": "the handle force before the clamp and slew limit",
    "w_grip_dev": "the device's grip, as a commanded width",
    "a_hand_dev": "the device handle's acceleration",
    "p_hand_dev": "the device handle's position",
    "v_hand_dev": "its velocity",
    "wdot_grip_dev": "the device grip's rate",
    "E_pc_render": "the energy the operator side's passivity controller dissipated (TDPA)",
    "seq_cmd_tx": "the command the operator side sent this tick (NaN: none)",
    "seq_cmd_rx": "the command the robot side follows",
    "seq_param_tx": "the parameter (or force) packet the robot side sent this tick",
    "seq_param_rx": "the packet the operator side renders from",
    "w0_std_hat": "the estimated width's standard deviation (NaN: the width is not estimated)",
    "F1_relax_true": "the part of F1_true its relaxing branches carry (0: the object does not "
                     "relax)",
    "k_relax_hat": "the estimated relaxing branch's stiffness (NaN: the model has no branch)",
    "tau_relax_hat": "the estimated relaxing branch's time constant",
    "k_relax_std_hat": "its stiffness's standard deviation",
    "tau_relax_std_hat": "its time constant's standard deviation",
    "model_hat": "the contact model of the flexible parameters: 0 Hunt-Crossley, 1 Kelvin-Voigt, "
                 "2 relaxing",
    "evidence_hc_hat": "select: the share of the last 1 s stretch's finger-force variation "
                       "Hunt-Crossley predicted with its parameters frozen at the stretch's start",
    "evidence_kv_hat": "select: the same for Kelvin-Voigt",
    "evidence_relax_hat": "select: the same for the relaxing contact",
    "k_relax_rx": "the relaxing branch's stiffness the operator side received (NaN: none)",
    "tau_relax_rx": "its time constant",
}
"""What each row of the column table means: a name with three entries is one per axis,
``_x``, ``_y``, ``_z`` (world frame)."""


def side(name: str) -> str:
    """Which part of the system writes a column of the table: ``simulator`` (its truth),
    ``robot side``, ``operator side``, or ``both`` (the time)."""
    if name == "t":
        return "both"
    role = name.rpartition("_")[2]
    if role == "true":
        return "simulator"
    if role in ("meas", "filt", "hat") or name in ("p_cmd_rx", "w_cmd_rx", "seq_cmd_rx",
                                                   "seq_param_tx"):
        return "robot side"
    return "operator side"


KEYS: dict[str, str] = {
    "t": "dt, duration",
    "p_cmd_tx": "operator.motion", "w_cmd_tx": "operator.grip, operator.hold_width",
    "p_cmd_rx": "channel.forward, safety", "w_cmd_rx": "channel.forward, safety",
    "F1_meas": "sensors.finger_force", "w_meas": "sensors.grip_width",
    "p_ee_meas": "sensors.ee_pose", "v_ee_meas": "sensors.ee_twist",
    "f_wrist_meas": "sensors.wrist_wrench",
    "K_true": "object.contact, object.changes", "B_true": "object.contact, object.changes",
    "n_true": "object.contact, object.changes", "F1_relax_true": "object.contact.relax",
    "m_hat": "estimation.inertial", "f_wrist_hat": "estimation.inertial",
    "b_wrist_hat": "estimation.inertial", "m_std_hat": "estimation.inertial",
    "inert_flags_hat": "estimation.inertial",
    "param_age_rx": "channel.backward, estimation.packet_rate",
    "F_finger_render": "operator_side", "f_hand_render": "operator_side",
    "fade_gain_render": "operator_side", "E_hand_po": "operator_side",
    "E_finger_po": "operator_side", "F_finger_raw": "operator_side",
    "f_hand_raw": "operator_side", "E_pc_render": "operator_side.architecture",
    "w_grip_dev": "operator_side.device, operator_side.hand", "a_hand_dev": "operator_side.device",
    "p_hand_dev": "operator_side.device", "v_hand_dev": "operator_side.device",
    "wdot_grip_dev": "operator_side.device",
    "seq_cmd_tx": "channel.forward", "seq_cmd_rx": "channel.forward",
    "seq_param_tx": "channel.backward, channel.deadband", "seq_param_rx": "channel.backward",
}
"""The scenario keys each column of the table depends on most directly; a column not named
here takes its role's (:func:`keys`)."""


def keys(name: str) -> str:
    """The scenario keys column-table entry ``name`` depends on most directly."""
    if name in KEYS:
        return KEYS[name]
    role = name.rpartition("_")[2]
    return {"true": "object, robot", "filt": "signals", "hat": "estimation.flexible",
            "rx": "channel.backward, channel.deadband"}[role]


def dictionary_markdown() -> str:
    """The column dictionary as a Markdown table: each column, its unit, the side that writes
    it, its meaning and the scenario keys it depends on (``docs/columns.md`` holds it;
    ``tests/test_record.py`` checks that the two agree)."""
    lines = ["| column | unit | written by | meaning | scenario keys |",
             "|---|---|---|---|---|"]
    for name, width, unit in _SPEC:
        if width == 1:
            shown = name
        else:
            base, _, role = name.rpartition("_")
            shown = f"{base}_{{x,y,z}}_{role}"
        lines.append(f"| `{shown}` | {unit} | {side(name)} | {MEANING[name]} | "
                     f"`{keys(name)}` |")
    return "\n".join(lines) + "\n"


class Col(IntEnum):
    """Index of each column in the record array, e.g. ``Col.F1_TRUE``; the order of
    :data:`COLUMNS` (``tests/test_record.py`` checks that the two agree)."""

    T = 0
    P_CMD_X_TX = 1
    P_CMD_Y_TX = 2
    P_CMD_Z_TX = 3
    W_CMD_TX = 4
    P_CMD_X_RX = 5
    P_CMD_Y_RX = 6
    P_CMD_Z_RX = 7
    W_CMD_RX = 8
    P_EE_X_TRUE = 9
    P_EE_Y_TRUE = 10
    P_EE_Z_TRUE = 11
    V_EE_X_TRUE = 12
    V_EE_Y_TRUE = 13
    V_EE_Z_TRUE = 14
    A_EE_X_TRUE = 15
    A_EE_Y_TRUE = 16
    A_EE_Z_TRUE = 17
    A_OBJ_X_TRUE = 18
    A_OBJ_Y_TRUE = 19
    A_OBJ_Z_TRUE = 20
    W_TRUE = 21
    S_TRUE = 22
    X1_TRUE = 23
    X2_TRUE = 24
    X1DOT_TRUE = 25
    F1_TRUE = 26
    F2_TRUE = 27
    F_WRIST_X_TRUE = 28
    F_WRIST_Y_TRUE = 29
    F_WRIST_Z_TRUE = 30
    SLIP_TRUE = 31
    F1_MEAS = 32
    W_MEAS = 33
    P_EE_X_MEAS = 34
    P_EE_Y_MEAS = 35
    P_EE_Z_MEAS = 36
    V_EE_X_MEAS = 37
    V_EE_Y_MEAS = 38
    V_EE_Z_MEAS = 39
    F_WRIST_X_MEAS = 40
    F_WRIST_Y_MEAS = 41
    F_WRIST_Z_MEAS = 42
    F1_FILT = 43
    W_FILT = 44
    A_EE_X_FILT = 45
    A_EE_Y_FILT = 46
    A_EE_Z_FILT = 47
    F_WRIST_X_FILT = 48
    F_WRIST_Y_FILT = 49
    F_WRIST_Z_FILT = 50
    X_FILT = 51
    XDOT_FILT = 52
    K_TRUE = 53
    B_TRUE = 54
    N_TRUE = 55
    K_HAT = 56
    B_HAT = 57
    N_HAT = 58
    F1_HAT = 59
    M_X_HAT = 60
    M_Y_HAT = 61
    M_Z_HAT = 62
    F_WRIST_X_HAT = 63
    F_WRIST_Y_HAT = 64
    F_WRIST_Z_HAT = 65
    B_WRIST_X_HAT = 66
    B_WRIST_Y_HAT = 67
    B_WRIST_Z_HAT = 68
    W0_HAT = 69
    K_STD_HAT = 70
    B_STD_HAT = 71
    N_STD_HAT = 72
    M_STD_HAT = 73
    FLEX_FLAGS_HAT = 74
    INERT_FLAGS_HAT = 75
    K_RX = 76
    B_RX = 77
    N_RX = 78
    M_X_RX = 79
    M_Y_RX = 80
    M_Z_RX = 81
    FLEX_FLAGS_RX = 82
    INERT_FLAGS_RX = 83
    PARAM_AGE_RX = 84
    F_FINGER_RENDER = 85
    F_HAND_X_RENDER = 86
    F_HAND_Y_RENDER = 87
    F_HAND_Z_RENDER = 88
    FADE_GAIN_RENDER = 89
    E_HAND_PO = 90
    E_FINGER_PO = 91
    F_FINGER_RAW = 92
    F_HAND_X_RAW = 93
    F_HAND_Y_RAW = 94
    F_HAND_Z_RAW = 95
    W_GRIP_DEV = 96
    A_HAND_X_DEV = 97
    A_HAND_Y_DEV = 98
    A_HAND_Z_DEV = 99
    P_HAND_X_DEV = 100
    P_HAND_Y_DEV = 101
    P_HAND_Z_DEV = 102
    V_HAND_X_DEV = 103
    V_HAND_Y_DEV = 104
    V_HAND_Z_DEV = 105
    WDOT_GRIP_DEV = 106
    E_PC_RENDER = 107
    SEQ_CMD_TX = 108
    SEQ_CMD_RX = 109
    SEQ_PARAM_TX = 110
    SEQ_PARAM_RX = 111
    W0_STD_HAT = 112
    F1_RELAX_TRUE = 113
    K_RELAX_HAT = 114
    TAU_RELAX_HAT = 115
    K_RELAX_STD_HAT = 116
    TAU_RELAX_STD_HAT = 117
    MODEL_HAT = 118
    EVIDENCE_HC_HAT = 119
    EVIDENCE_KV_HAT = 120
    EVIDENCE_RELAX_HAT = 121
    K_RELAX_RX = 122
    TAU_RELAX_RX = 123

N_COLUMNS = len(COLUMNS)
