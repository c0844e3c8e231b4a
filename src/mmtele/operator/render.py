"""Local models of the operator side: finger force and hand force from the latest parameters.

From the latest parameter packet and the device's own state (never the delayed measurements):

- **Finger force** on the device's gripper: the contact model the packet names
  (:mod:`mmtele.models.contact`) on a local object of width ``w0_hat``, penetrated by the device's
  gripper width ``w_m`` [m]::

      x_m = (w0_hat - w_m) / 2
      F_grip = K_hat x_m^n_hat + B_hat x_m^n_hat xdot_m     (Hunt-Crossley)
      F_grip = K_hat x_m + B_hat xdot_m                      (Kelvin-Voigt)

  With ``shift`` on (``operator_side.render_shift``), and only while the contact pushes, the
  object's shift load on finger 1 from the inertial model and the handle's own acceleration is
  added::

      F_grip += -m_hat_y a_m_y / 2                          (the two sub-models together)

  so that the operator's finger feels the force's variation under acceleration that a contact
  model of a held grip cannot produce. It is a force on the gripper's port driven by the
  handle's acceleration: the gripper port's passivity observer counts its energy, and in a held
  grip (``xdot_m = 0``) it does no work.
  The finger force is scaled to the device by ``1 / grip_force_scale`` and clamped to
  ``[0, grip_force_limit]``.
- **Hand force** on the device's handle: the reaction of the carried object on the hand::

      F_hand = -m_hat (a_m - g) / hand_force_scale

  with ``m_hat`` per world axis as the packet carries it (the thesis estimates one per axis),
  clamped in norm to ``hand_force_limit`` (omega.7-like: 12 N translational, 8 N gripper).

:func:`render_step` is this open-loop rendering, for an operator that is a position source whose
acceleration ``a_m`` the device reports; a hand that closes the loop is rendered passively through
a proxy instead (:mod:`mmtele.operator.coupling`). Before the first packet arrives nothing is
rendered. ``g`` is the operator side's own (:class:`RenderParams`), never the robot side's.
"""

from __future__ import annotations

import math
from enum import IntEnum
from typing import NamedTuple

import numpy as np
from numba import njit
from numpy.typing import NDArray

from mmtele.channel.packets import ParamPacket
from mmtele.models.contact import CONTACT_RELAXING, contact_force, contact_model_of
from mmtele.models.relaxing import TAU_GRID, relaxing_force, strain_at, strains_step


class RenderParams(NamedTuple):
    """Device scaling and limits."""

    grip_force_scale: float  # robot finger force per device gripper force [-]
    hand_force_scale: float  # robot wrist force per device handle force [-]
    grip_force_limit: float  # device gripper force limit [N]
    hand_force_limit: float  # device handle force limit (norm) [N]
    g_x: float  # gravity the local models assume [m/s^2]
    g_y: float
    g_z: float
    shift: float = 0.0  # 1: render the object's shift load on the gripper, 0: the contact alone
    grip_slew: float = math.inf  # the most the device gripper force moves in one tick [N]
    hand_slew: float = math.inf  # the most each axis of the handle force moves in one tick [N]
    h: float = 1e-3  # the tick [s], for a relaxing contact's branch


class Render(IntEnum):
    """Index of each entry of the rendered output, shape (N_OUT,)."""

    F_FINGER = 0  # device gripper force, clamped [N]
    F_HAND = 1  # device handle force, clamped [N], 3 entries
    F_FINGER_RAW = 4  # before the clamp [N]
    F_HAND_RAW = 5  # before the clamp [N], 3 entries
    N_OUT = 8


@njit(cache=True)
def rendered_finger_force(model: int, x: float, xdot: float, K: float, B: float, n: float,
                          k_r: float, tau_r: float, strains: NDArray[np.float64]) -> float:
    """The local contact's force [N]: the model's, and for the relaxing contact its branch's
    ``k_r u(tau_r)`` beside it, ``u`` the strain the local penetration built on the grid's time
    constants (``strains``, :data:`~mmtele.models.relaxing.TAU_GRID`), read at ``tau_r`` [s]."""
    if model == CONTACT_RELAXING and k_r > 0.0 and tau_r > 0.0:
        q = k_r * strain_at(strains, TAU_GRID, tau_r)  # q = k_r u
        return relaxing_force(model, x, xdot, K, B, n, q)
    return contact_force(model, x, xdot, K, B, n)


@njit(cache=True)
def render_step(
    params: NDArray[np.float64],
    have_params: bool,
    w_m: float,
    wdot_m: float,
    a_m_W: NDArray[np.float64],
    rp: RenderParams,
    out: NDArray[np.float64],
    branch: NDArray[np.float64],
) -> None:
    """Render finger and hand force from a parameter packet row ``params`` (ParamPacket layout).

    Inputs: commanded width ``w_m`` [m] and its rate [m/s]; handle acceleration ``a_m_W``
    [m/s^2], shape (3,). Output ``out``, shape (N_OUT,), layout :class:`Render`. State:
    ``branch`` (N_GRID,), a relaxing contact's branch strain [m] on each time constant of
    :data:`~mmtele.models.relaxing.TAU_GRID` (:func:`~mmtele.models.relaxing.strains_step`).
    """
    for i in range(out.shape[0]):
        out[i] = 0.0
    if not have_params:
        return
    x_m = 0.5 * (params[ParamPacket.W0] - w_m)  # x_m = (w0_hat - w_m) / 2
    xdot_m = -0.5 * wdot_m
    model = contact_model_of(params[ParamPacket.CONTACT])
    k_r, tau_r = params[ParamPacket.K_R], params[ParamPacket.TAU_R]
    known = math.isfinite(k_r) and math.isfinite(tau_r)
    F_grip = rendered_finger_force(model, x_m, xdot_m, params[ParamPacket.K],
                                   params[ParamPacket.B], params[ParamPacket.N_EXP],
                                   k_r if known else 0.0, tau_r if known else 0.0, branch)
    # the strains follow the local penetration always, on every time constant of the grid: a
    # time constant estimated later, or a class chosen later, reads the strain the grip built
    strains_step(branch, TAU_GRID, x_m, xdot_m, rp.h)
    if rp.shift > 0.0 and F_grip > 0.0:  # only on a contact that pushes
        F_grip += shift_load(params[ParamPacket.M + 1], a_m_W[1])
    f_finger = F_grip / rp.grip_force_scale
    if not math.isfinite(f_finger):
        f_finger = 0.0
    out[Render.F_FINGER_RAW] = f_finger
    g = (rp.g_x, rp.g_y, rp.g_z)
    for i in range(3):
        m_hat = params[ParamPacket.M + i]
        f = -m_hat * (a_m_W[i] - g[i]) / rp.hand_force_scale  # F_hand = -m (a - g) / scale
        out[Render.F_HAND_RAW + i] = f if math.isfinite(f) else 0.0
    clamp_to_device(rp, out)


@njit(cache=True, inline="always")
def shift_load(m_y: float, a_y: float) -> float:
    """The object's shift load on finger 1 [N]: ``-m a_y / 2``, from the inertial model's mass
    along the closing axis ``m_y`` [kg] and the handle's acceleration along it ``a_y``
    [m/s^2]. Finger 1 sits on +y; under an acceleration along y the object presses on the
    finger behind it, so that ``F1 - F2 = -m a_y`` (the plant's coupling of the two sub-models,
    :mod:`mmtele.physics.plant`) and finger 1 carries half of it. NaN-free: 0 for a mass or
    acceleration that is not finite."""
    f = -0.5 * m_y * a_y  # F1 - F_grip = -m a_y / 2
    return f if math.isfinite(f) else 0.0


@njit(cache=True)
def clamp_to_device(rp: RenderParams, out: NDArray[np.float64]) -> None:
    """The device's limits: the finger force into ``[0, grip_force_limit]``, the handle force's
    norm to ``hand_force_limit`` (direction kept), from the raw entries of ``out``. A raw force
    that is not finite renders as zero (on every axis, for the handle): never NaN to a
    device."""
    f = out[Render.F_FINGER_RAW]
    out[Render.F_FINGER] = min(max(f, 0.0), rp.grip_force_limit) if math.isfinite(f) else 0.0
    norm = math.sqrt(out[Render.F_HAND_RAW] ** 2 + out[Render.F_HAND_RAW + 1] ** 2
                     + out[Render.F_HAND_RAW + 2] ** 2)
    if not math.isfinite(norm):
        scale = 0.0
    else:
        scale = rp.hand_force_limit / norm if norm > rp.hand_force_limit else 1.0
    for i in range(3):
        out[Render.F_HAND + i] = out[Render.F_HAND_RAW + i] * scale if scale > 0.0 else 0.0


@njit(cache=True, inline="always")
def slew(previous: float, target: float, step: float) -> float:
    """``target`` [N], moved from ``previous`` [N] by at most ``step`` [N]: the rate limit on
    what the device is told, whatever the loop before it did (a stall, a late packet, a model
    switch)."""
    return previous + min(max(target - previous, -step), step)
