"""The columns of a run's time series: every true signal beside the measured one.

One row per tick. Names follow the physics and end with their role: ``_true`` (simulator truth),
``_meas`` (sensor output), ``_filt`` (after the robot side's filters), ``_hat`` (estimates and
predictions), ``_rx`` (what the operator side has received), ``_render`` (forces on the device).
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


_SPEC: list[tuple[str, int, str]] = [
    ("t", 1, "s"),
    ("p_cmd_tx", 3, "m"),  # operator's command as sent
    ("w_cmd_tx", 1, "m"),
    ("p_cmd_rx", 3, "m"),  # command held by the robot side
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
    ("K_hat", 1, "N/m^n"),
    ("B_hat", 1, "N s/m^(n+1)"),
    ("n_hat", 1, "-"),
    ("F1_hat", 1, "N"),  # a-priori prediction of the finger force
    ("m_hat", 3, "kg"),
    ("f_wrist_hat", 3, "N"),  # a-priori prediction of the wrist force
    ("K_rx", 1, "N/m^n"),
    ("B_rx", 1, "N s/m^(n+1)"),
    ("n_rx", 1, "-"),
    ("m_rx", 3, "kg"),
    ("param_age_rx", 1, "s"),  # age of the parameters the operator side renders with
    ("F_finger_render", 1, "N"),
    ("f_hand_render", 3, "N"),
    ("F_finger_raw", 1, "N"),  # before the device clamp
    ("f_hand_raw", 3, "N"),
    ("w_grip_master", 1, "m"),  # the device grip, as a commanded width
    ("a_hand_master", 3, "m/s^2"),  # the device handle acceleration
]

COLUMNS, _UNITS = _expand(_SPEC)
UNITS: dict[str, str] = dict(zip(COLUMNS, _UNITS, strict=True))

Col = IntEnum("Col", {name.upper(): i for i, name in enumerate(COLUMNS)}, start=0)  # type: ignore[misc]
"""Index of each column in the record array, e.g. ``Col.F1_TRUE``."""

N_COLUMNS = len(COLUMNS)
