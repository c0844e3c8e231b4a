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

    m = sc.operator_side
    x_d = 0.5 * (sc.object.width - c("w_grip_dev"))
    xdot_d = -0.5 * c("wdot_grip_dev")
    F = contact_forces(CONTACT_MODELS[sc.object.contact.model], x_d, xdot_d, c("K_true"),
                       c("B_true"), c("n_true"))
    F_env = np.clip(F / m.grip_force_scale, 0.0, m.grip_force_limit)
    a = np.column_stack([c(f"a_hand_{ax}_dev") for ax in "xyz"])
    f_env = -sc.object.mass * (a - GRAVITY_W) / m.hand_force_scale
    norm = np.linalg.norm(f_env, axis=1)
    scale = np.where(norm > m.hand_force_limit, m.hand_force_limit / np.maximum(norm, 1e-12), 1.0)
    return F_env, f_env * scale[:, None]


_ENV = ("w_grip_dev", "wdot_grip_dev", "K_true", "B_true", "n_true",
        "a_hand_x_dev", "a_hand_y_dev", "a_hand_z_dev")
_NAMES = ("t", *_ENV, "F_finger_render", "f_hand_x_render", "f_hand_y_render",
          "f_hand_z_render", "E_hand_po", "E_finger_po", "E_pc_render", "p_cmd_x_rx",
          "p_cmd_y_rx", "p_cmd_z_rx", "p_ee_x_true", "p_ee_y_true", "p_ee_z_true", "slip_true")


def _teleop_summary(sums: dict[str, float], n_win: int, n_all: int, n_slip: int, finite: bool,
                    ports: dict[str, dict[str, float]],
                    steps: tuple[float, float, float]) -> dict[str, Any]:
    """The teleoperation metrics from the sums over the record: the rendered forces' RMS error
    against the environment's in percent of its RMS (NaN where nothing was rendered or a value
    was not finite), the ports' energies, the largest force steps and the robot's tracking."""
    step_grip, step_hand, pc_final = steps

    def rel(e2: float, r2: float) -> float:
        if n_win == 0 or r2 == 0.0 or not finite:
            return float("nan")
        return 100.0 * float(np.sqrt(e2 / n_win)) / float(np.sqrt(r2 / n_win))

    po = {port: {"max_J": st["max"], "final_J": st["final"],
                 "growth_second_half_J": st["half_max"] - st["half_first"]}
          for port, st in ports.items()}
    stable = all(p["max_J"] <= E_BOUND for p in po.values())
    return {
        "grip_error_pct": rel(sums["grip_e2"], sums["grip_r2"]),
        "hand_error_pct": rel(sums["hand_e2"], sums["hand_r2"]),
        "grip_rms_env_N": float(np.sqrt(sums["grip_r2"] / n_win)) if n_win else float("nan"),
        "hand_rms_env_N": float(np.sqrt(sums["hand_r2"] / n_win)) if n_win else float("nan"),
        "po": po,
        "stable": bool(stable),
        "energy_bound_J": E_BOUND,
        "max_step_grip_N": step_grip,
        "max_step_hand_N": step_hand,
        "pc_dissipated_J": pc_final,
        "robot_tracking_rms_mm": float(1e3 * np.sqrt(sums["track2"] / n_all)),
        "slip_fraction": n_slip / n_all,
    }


def teleop_metrics(record: Any, columns: tuple[str, ...] | None, sc: Scenario,
                   t_from: float = 0.0) -> dict[str, Any]:
    """Transparency from ``t_from`` [s] on, stability and force jumps over the whole run.
    ``record``: an array (N, len(columns)) or a :class:`~mmtele.analysis.source.RecordSource`,
    read a block at a time."""
    from mmtele.analysis.source import ArraySource, RecordSource

    src = record if isinstance(record, RecordSource) else ArraySource(record, columns or ())
    if src.n_rows == 0:
        raise ValueError("an empty record has no teleoperation metrics")
    t_half = 0.5 * float(src.last(["t"])[0])
    sums = dict.fromkeys(("grip_e2", "grip_r2", "hand_e2", "hand_r2", "track2"), 0.0)
    n_win = n_all = n_slip = 0
    finite = True
    ports = {p: {"max": -np.inf, "half_max": -np.inf, "half_first": np.nan, "final": np.nan}
             for p in ("hand", "grip")}
    step_grip = step_hand = 0.0
    prev: tuple[float, NDArray[np.float64]] | None = None
    pc_final = np.nan
    at = {n: i for i, n in enumerate(_NAMES)}
    for blk in src.blocks(_NAMES):
        def c(name: str, b: NDArray[np.float64] = blk) -> NDArray[np.float64]:
            return b[:, at[name]]

        t = c("t")
        win = t >= t_from
        F_env, f_env = environment_forces(blk, _NAMES, sc)
        F_r = c("F_finger_render")
        f_r = np.column_stack([c(f"f_hand_{ax}_render") for ax in "xyz"])
        e_grip = (F_r - F_env)[win]
        e_hand = np.linalg.norm(f_r - f_env, axis=1)[win]
        finite = finite and bool(np.all(np.isfinite(e_grip)) and np.all(np.isfinite(e_hand)))
        sums["grip_e2"] += float(np.sum(e_grip**2))
        sums["grip_r2"] += float(np.sum(F_env[win] ** 2))
        sums["hand_e2"] += float(np.sum(e_hand**2))
        sums["hand_r2"] += float(np.sum(np.sum(f_env[win] ** 2, axis=1)))
        n_win += int(win.sum())
        half = t >= t_half
        for port, col in (("hand", "E_hand_po"), ("grip", "E_finger_po")):
            E, st = c(col), ports[port]
            st["max"] = max(st["max"], float(np.nanmax(E, initial=-np.inf)))
            if half.any():
                if np.isnan(st["half_first"]):
                    st["half_first"] = float(E[half][0])
                st["half_max"] = max(st["half_max"], float(np.nanmax(E[half], initial=-np.inf)))
            st["final"] = float(E[-1])
        F_all = F_r if prev is None else np.concatenate(([prev[0]], F_r))
        f_all = f_r if prev is None else np.vstack((prev[1], f_r))
        step_grip = max(step_grip, float(np.nanmax(np.abs(np.diff(F_all)), initial=0.0)))
        step_hand = max(step_hand, float(np.nanmax(np.linalg.norm(np.diff(f_all, axis=0),
                                                                 axis=1), initial=0.0)))
        prev = (float(F_r[-1]), f_r[-1:].copy())
        pc_final = float(c("E_pc_render")[-1])
        sums["track2"] += float(np.sum(sum((c(f"p_cmd_{ax}_rx") - c(f"p_ee_{ax}_true")) ** 2
                                           for ax in "xyz")))
        n_slip += int(np.sum(c("slip_true") > 0.5))
        n_all += t.size

    return _teleop_summary(sums, n_win, n_all, n_slip, finite, ports,
                           (step_grip, step_hand, pc_final))
