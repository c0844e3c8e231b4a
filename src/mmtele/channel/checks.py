"""What a received packet's fields may hold: a box per field, and a speed limit for commands.

Every field of a packet row (after SEQ and STAMP) has a range ``lo_i <= v_i <= hi_i``; a value
outside it, or one that is not finite, makes the whole packet refused (``range``). A field whose
``nan_ok_i`` is set may also be NaN (a standard deviation or an identifiability bit not assessed).
A command's velocity must besides have a norm of at most ``speed``::

    ok = all_i( lo_i <= v_i <= hi_i  or  (nan_ok_i and isnan(v_i)) )
         and (kind != command or |v_V| <= speed)

The boxes come from the scenario's ``safety`` section (:class:`~mmtele.scenario.SafetyConfig`):
for commands the workspace box, the velocity limit and the gripper's width range; for parameter
packets the estimators' physical box (``K > 0``, ``B >= 0``, ``0 < n <= 5``, ``w0 > 0``) with upper
limits on stiffness, damping and mass. The receiver (:mod:`mmtele.channel.receiver`) applies the
box before a packet can become the reference, so a refused packet changes nothing: the side keeps
its last good packet.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, NamedTuple

import numpy as np
from numba import njit
from numpy.typing import NDArray

from mmtele.channel.packets import KIND_COMMAND, KIND_PARAMS, CommandPacket, ParamPacket

if TYPE_CHECKING:
    from mmtele.scenario import SafetyConfig

MAX_FIELDS = max(int(CommandPacket.N_FIELDS), int(ParamPacket.N_FIELDS), 16)
"""Room in a box for the largest packet row."""

_TINY = 1e-300  # "greater than zero" as a closed bound


class FieldBox(NamedTuple):
    """The ranges a packet's fields may take (index as the packet row; SEQ and STAMP unused)."""

    lo: NDArray[np.float64]  # (MAX_FIELDS,)
    hi: NDArray[np.float64]  # (MAX_FIELDS,)
    nan_ok: NDArray[np.int64]  # (MAX_FIELDS,) 1: NaN allowed
    speed: float  # commands: the velocity's largest norm [m/s]; inf: no limit


def open_box() -> FieldBox:
    """Any finite value in every field."""
    return FieldBox(np.full(MAX_FIELDS, -np.inf), np.full(MAX_FIELDS, np.inf),
                    np.zeros(MAX_FIELDS, dtype=np.int64), math.inf)


def command_box(workspace_lo: tuple[float, float, float],
                workspace_hi: tuple[float, float, float], speed_max: float,
                width_max: float) -> FieldBox:
    """A command's box: position in the workspace [m], speed at most ``speed_max`` [m/s], width
    in ``0..width_max`` [m], the fade gain in ``0..1``; every other field finite."""
    b = open_box()
    for i in range(3):
        b.lo[CommandPacket.P + i] = workspace_lo[i]
        b.hi[CommandPacket.P + i] = workspace_hi[i]
        b.lo[CommandPacket.V + i] = -speed_max
        b.hi[CommandPacket.V + i] = speed_max
    b.lo[CommandPacket.W] = 0.0
    b.hi[CommandPacket.W] = width_max
    b.lo[CommandPacket.GAIN], b.hi[CommandPacket.GAIN] = 0.0, 1.0
    return b._replace(speed=float(speed_max))


def param_box(stiffness_max: float, damping_max: float, mass_max: float,
              width_max: float) -> FieldBox:
    """A parameter packet's box: the estimators' physical range with upper limits."""
    b = open_box()
    b.lo[ParamPacket.K], b.hi[ParamPacket.K] = _TINY, stiffness_max
    b.lo[ParamPacket.B], b.hi[ParamPacket.B] = 0.0, damping_max
    b.lo[ParamPacket.N_EXP], b.hi[ParamPacket.N_EXP] = _TINY, 5.0
    b.lo[ParamPacket.W0], b.hi[ParamPacket.W0] = _TINY, width_max
    for i in range(3):
        b.lo[ParamPacket.M + i], b.hi[ParamPacket.M + i] = 0.0, mass_max
    for f in (ParamPacket.STD_K, ParamPacket.STD_B, ParamPacket.STD_N, ParamPacket.STD_M):
        b.lo[f] = 0.0
        b.nan_ok[f] = 1  # not assessed
    for f in (ParamPacket.FLAGS_FLEX, ParamPacket.FLAGS_INERT):
        b.lo[f], b.hi[f] = -1.0, 255.0
        b.nan_ok[f] = 1
    b.lo[ParamPacket.CONTACT], b.hi[ParamPacket.CONTACT] = 0.0, 255.0
    b.lo[ParamPacket.K_R], b.hi[ParamPacket.K_R] = 0.0, stiffness_max
    b.lo[ParamPacket.TAU_R], b.hi[ParamPacket.TAU_R] = _TINY, 1000.0
    for f in (ParamPacket.K_R, ParamPacket.TAU_R):
        b.nan_ok[f] = 1  # a model without a branch
    return b


def box_for(kind: int, s: SafetyConfig) -> FieldBox:
    """The box a receiver of ``kind`` applies under a scenario's ``safety`` section."""
    if kind == KIND_COMMAND:
        return command_box(s.workspace_lo, s.workspace_hi, s.speed_max, s.width_max)
    if kind == KIND_PARAMS:
        return param_box(s.stiffness_max, s.damping_max, s.mass_max, s.width_max)
    return open_box()


@njit(cache=True)
def fields_ok(kind: int, row: NDArray[np.float64], n: int, lo: NDArray[np.float64],
              hi: NDArray[np.float64], nan_ok: NDArray[np.int64], speed: float) -> bool:
    """Whether the ``n`` fields of the packet ``row`` (SEQ and STAMP first, not checked) lie in
    the box."""
    for i in range(2, n):
        v = row[i]
        if math.isnan(v):
            if nan_ok[i] == 0:
                return False
        elif not (lo[i] <= v <= hi[i]):  # also refuses +-inf against finite bounds
            return False
        elif math.isinf(v):
            return False
    if kind == KIND_COMMAND:
        v0 = row[CommandPacket.V]
        v1 = row[CommandPacket.V + 1]
        v2 = row[CommandPacket.V + 2]
        if math.sqrt(v0 * v0 + v1 * v1 + v2 * v2) > speed:  # |v| <= speed
            return False
    return True
