"""Stability and transparency of a teleoperation run, from its record (the delay study's metrics).

**Transparency** is judged at the operator's own state: what the operator feels against what the
true object would have made them feel if held directly in the device, at the device's gripper
width and rate and its handle's acceleration::

    F_env = F_HC(x_d, xdot_d; K, B, n) / grip_scale,   x_d = (w0 - w_d) / 2
    f_env = -m (a_d - g) / hand_scale

with the object's true parameters (which may step mid-run), both limited to what the device can
render (the same clamp the rendering meets, so no architecture is blamed for the device's limits).
The error is ``RMS(f_rendered - f_env) / RMS(f_env)`` over the window, for the grip and for the
hand (the norm of the 3-vector) separately.

**Stability** is the passivity observer's verdict at each port: the energy the port has given the
operator, ``E(t) = sum f . v h``. A teleoperator that renders a passive object gives back at most
what the object can store; the bound :data:`E_BOUND` is an order of magnitude above that (the
squeezed object's elastic energy at the device is about 20 mJ, the carried block's kinetic energy
4 mJ). A run is stable when neither port's energy exceeds it; the growth over the run's second half
is reported beside it.

**Force jumps**: the largest change of either rendered force from one tick to the next.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from mmtele.models.contact import CONTACT_MODELS, contact_forces
from mmtele.models.inertial import GRAVITY_W
from mmtele.scenario import Scenario

E_BOUND = 0.05
"""Energy [J] a port may give the operator before the run counts as unstable."""


def _col(record: NDArray[np.float64], columns: tuple[str, ...], name: str) -> NDArray[np.float64]:
    return record[:, columns.index(name)]


def environment_forces(record: NDArray[np.float64], columns: tuple[str, ...],
                       sc: Scenario) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The true object's forces at the device's state: grip (N,) and hand (N, 3) [N], clamped to
    the device's limits."""
    def c(name: str) -> NDArray[np.float64]:
        return _col(record, columns, name)

    m = sc.master
    x_d = 0.5 * (sc.object.width - c("w_grip_master"))
    xdot_d = -0.5 * c("wdot_grip_master")
    F = contact_forces(CONTACT_MODELS[sc.object.contact.model], x_d, xdot_d, c("K_true"),
                       c("B_true"), c("n_true"))
    F_env = np.clip(F / m.grip_force_scale, 0.0, m.grip_force_limit)
    a = np.column_stack([c(f"a_hand_{ax}_master") for ax in "xyz"])
    f_env = -sc.object.mass * (a - GRAVITY_W) / m.hand_force_scale
    norm = np.linalg.norm(f_env, axis=1)
    scale = np.where(norm > m.hand_force_limit, m.hand_force_limit / np.maximum(norm, 1e-12), 1.0)
    return F_env, f_env * scale[:, None]


def _rel_rms(err: NDArray[np.float64], ref: NDArray[np.float64]) -> float:
    den = float(np.sqrt(np.mean(ref**2))) if ref.size else 0.0
    if den == 0.0 or not np.all(np.isfinite(err)):
        return float("nan")
    return 100.0 * float(np.sqrt(np.mean(err**2))) / den


def teleop_metrics(record: NDArray[np.float64], columns: tuple[str, ...], sc: Scenario,
                   t_from: float = 0.0) -> dict[str, Any]:
    """Transparency from ``t_from`` [s] on, stability and force jumps over the whole run."""
    def c(name: str) -> NDArray[np.float64]:
        return _col(record, columns, name)

    t = c("t")
    win = t >= t_from
    F_env, f_env = environment_forces(record, columns, sc)
    F_r = c("F_finger_render")
    f_r = np.column_stack([c(f"f_hand_{ax}_render") for ax in "xyz"])
    grip_err = _rel_rms((F_r - F_env)[win], F_env[win])
    hand_err = _rel_rms(np.linalg.norm(f_r - f_env, axis=1)[win],
                        np.linalg.norm(f_env, axis=1)[win])
    half = t >= 0.5 * t[-1]
    ports: dict[str, Any] = {}
    for port, col in (("hand", "E_hand_po"), ("grip", "E_finger_po")):
        E = c(col)
        ports[port] = {"max_J": float(np.nanmax(E)), "final_J": float(E[-1]),
                       "growth_second_half_J": float(np.nanmax(E[half]) - E[half][0])}
    stable = all(p["max_J"] <= E_BOUND for p in ports.values())
    return {
        "grip_error_pct": grip_err,
        "hand_error_pct": hand_err,
        "grip_rms_env_N": float(np.sqrt(np.mean(F_env[win] ** 2))),
        "hand_rms_env_N": float(np.sqrt(np.mean(np.sum(f_env[win] ** 2, axis=1)))),
        "po": ports,
        "stable": bool(stable),
        "energy_bound_J": E_BOUND,
        "max_step_grip_N": float(np.nanmax(np.abs(np.diff(F_r)), initial=0.0)),
        "max_step_hand_N": float(np.nanmax(np.linalg.norm(np.diff(f_r, axis=0), axis=1),
                                           initial=0.0)),
        "pc_dissipated_J": float(c("E_pc_master")[-1]),
        "robot_tracking_rms_mm": float(1e3 * np.sqrt(np.mean(
            sum((c(f"p_cmd_{ax}_rx") - c(f"p_ee_{ax}_true")) ** 2 for ax in "xyz")))),
        "slip_fraction": float(np.mean(c("slip_true") > 0.5)),
    }
