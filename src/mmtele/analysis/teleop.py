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

A relaxing object (``object.contact.relax``) adds its Maxwell branches, driven by the device's
penetration as the simulator drives them by the robot's (:func:`branch_forces`), so that the
force the operator should feel includes what the object has not yet relaxed.

**Against the force the robot measured**: the rendered forces against what the robot's sensors
read at the same tick, ``F1_meas / grip_scale`` and ``-f_wrist_meas / hand_scale`` (limited as
above). It is the figure both engines have (a MuJoCo object has no true parameters to evaluate
at the device's state), and it counts the delay's own part: what the operator feels now against
what the robot is doing to the object now.

**Faded**: the share of the window in which the operator side rendered less than the whole
force (its fade gain below 1: parameters late, lost or refused), or none yet.

**What the grip did to the object**: the largest finger force the robot measured, the deepest
true penetration where the engine reports one, the share of the run the object slipped, and the
share of the window the object was in the grip (its measured finger force above
:data:`NOISE_FLOOR` times the sensor's noise). Where the measured force is at noise level (the
object was dropped) the error against it is not meaningful and is NaN, with the reason.

**Force jumps**: the largest change of either rendered force from one tick to the next.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from mmtele.analysis.meaningful import NOT_MEANINGFUL
from mmtele.models.contact import CONTACT_KELVIN_VOIGT, CONTACT_MODELS, contact_forces
from mmtele.models.inertial import GRAVITY_W
from mmtele.scenario import Scenario

E_BOUND = 0.05
"""Energy [J] a port may give the operator before the run counts as unstable."""


def _col(record: NDArray[np.float64], columns: tuple[str, ...], name: str) -> NDArray[np.float64]:
    return record[:, columns.index(name)]


def branch_forces(x: NDArray[np.float64], xdot: NDArray[np.float64], sc: Scenario,
                  q: NDArray[np.float64]) -> NDArray[np.float64]:
    """The object's relaxing branches' summed force [N] along a penetration ``x`` [m] at rate
    ``xdot`` [m/s], one row per tick, each branch exactly as the plant advances it::

        q <- a q + k tau (1 - a) xdot   in contact,   q <- a q   out of it,   a = exp(-h / tau)

    ``q`` (one entry per branch [N]) is the state before the first row, updated in place to the
    last row's, so that a record read a block at a time carries it. A first-order recursion is
    what ``scipy.signal.lfilter`` runs; written here it would be a Python loop per tick."""
    from scipy.signal import lfilter

    total = np.zeros(x.shape)
    on = np.isfinite(x) & np.isfinite(xdot) & (x > 0.0)
    drive = np.where(on, xdot, 0.0)
    for i, br in enumerate(sc.object.contact.relax):
        a = float(np.exp(-sc.dt / br.tau))
        y, _ = lfilter([br.k * br.tau * (1.0 - a)], [1.0, -a], drive, zi=[a * q[i]])
        q[i] = y[-1] if y.size else q[i]
        total += y
    return total


def environment_forces(record: NDArray[np.float64], columns: tuple[str, ...], sc: Scenario,
                       q: NDArray[np.float64] | None = None,
                       truth: dict[str, float] | None = None,
                       ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The true object's forces at the device's state: grip (N,) and hand (N, 3) [N], clamped to
    the device's limits. ``q``: a relaxing object's branch forces before the first row [N],
    carried to the last (:func:`branch_forces`; zeros when not given). ``truth``: the contact's
    ``K``, ``B``, ``n`` where the record has no true parameters (another engine's object: its
    batch reference, :mod:`mmtele.analysis.reference_fit`)."""
    def c(name: str) -> NDArray[np.float64]:
        if truth is not None and name in _PARAMS:
            return np.full(record.shape[0], truth[_PARAMS[name]])
        return _col(record, columns, name)

    m = sc.operator_side
    x_d = 0.5 * (sc.object.width - c("w_grip_dev"))
    xdot_d = -0.5 * c("wdot_grip_dev")
    model = CONTACT_MODELS[sc.object.contact.model]
    if sc.object.contact.relax:
        q = np.zeros(len(sc.object.contact.relax)) if q is None else q
        with np.errstate(invalid="ignore", over="ignore"):
            xn = np.where(x_d > 0.0, np.abs(x_d) ** c("n_true"), 0.0)
            F_e = (c("K_true") * x_d + c("B_true") * xdot_d if model == CONTACT_KELVIN_VOIGT
                   else c("K_true") * xn + c("B_true") * xn * xdot_d)  # before the clip
        F = np.where(x_d > 0.0, np.maximum(F_e + branch_forces(x_d, xdot_d, sc, q), 0.0), 0.0)
    else:
        F = contact_forces(model, x_d, xdot_d, c("K_true"), c("B_true"), c("n_true"))
    F_env = np.clip(F / m.grip_force_scale, 0.0, m.grip_force_limit)
    a = np.column_stack([c(f"a_hand_{ax}_dev") for ax in "xyz"])
    f_env = -sc.object.mass * (a - GRAVITY_W) / m.hand_force_scale
    norm = np.linalg.norm(f_env, axis=1)
    scale = np.where(norm > m.hand_force_limit, m.hand_force_limit / np.maximum(norm, 1e-12), 1.0)
    return F_env, f_env * scale[:, None]


_PARAMS = {"K_true": "K", "B_true": "B", "n_true": "n"}
_ENV = ("w_grip_dev", "wdot_grip_dev", "K_true", "B_true", "n_true",
        "a_hand_x_dev", "a_hand_y_dev", "a_hand_z_dev")
_NAMES = ("t", *_ENV, "F_finger_render", "f_hand_x_render", "f_hand_y_render",
          "f_hand_z_render", "E_hand_po", "E_finger_po", "E_pc_render", "p_cmd_x_rx",
          "p_cmd_y_rx", "p_cmd_z_rx", "p_ee_x_true", "p_ee_y_true", "p_ee_z_true", "slip_true",
          "F1_meas", "f_wrist_x_meas", "f_wrist_y_meas", "f_wrist_z_meas", "x1_true",
          "fade_gain_render")


def measured_forces(record: NDArray[np.float64], columns: tuple[str, ...],
                    sc: Scenario) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """What the robot's sensors read, as the device would render it: grip (N,) and hand (N, 3)
    [N], ``F1_meas / grip_scale`` and ``-f_wrist_meas / hand_scale`` (the wrist reads the force
    on the object, ``m (a - g)``; the hand feels its reaction), clamped to the device's limits."""
    m = sc.operator_side
    F = np.clip(_col(record, columns, "F1_meas") / m.grip_force_scale, 0.0, m.grip_force_limit)
    f = -np.column_stack([_col(record, columns, f"f_wrist_{ax}_meas") for ax in "xyz"]) \
        / m.hand_force_scale
    norm = np.linalg.norm(f, axis=1)
    with np.errstate(invalid="ignore"):
        scale = np.where(norm > m.hand_force_limit, m.hand_force_limit / np.maximum(norm, 1e-12),
                         1.0)
    return F, f * scale[:, None]


NOISE_FLOOR = 10.0
"""A measured force whose RMS over the window is under this many times its sensor's noise is at
noise level: the error against it is not meaningful, and the object is not in the grip."""


def noise_floors(sc: Scenario) -> dict[str, float]:
    """The measured grip and hand forces' noise level [N at the device]: :data:`NOISE_FLOOR`
    times the sensor's noise (the wrist's per-axis noise as a norm), over the force scale."""
    m, s = sc.operator_side, sc.sensors
    return {"grip": NOISE_FLOOR * s.finger_force.noise / m.grip_force_scale,
            "hand": NOISE_FLOOR * float(np.linalg.norm(s.wrist_wrench.noise))
            / m.hand_force_scale}


def _meas_error(sums: dict[str, float], port: str, floor: float,
                marks: dict[str, str]) -> float:
    """The rendered force's RMS error against the measured one [% of the measured RMS], over
    the window's ticks on which the sensor gave a finite sample (NaN: none, or a measured
    force at noise level, ``floor`` [N], with the reason in ``marks``)."""
    n = sums[f"{port}_m_n"]
    if n == 0.0 or sums[f"{port}_m_r2"] == 0.0:
        return float("nan")
    rms = float(np.sqrt(sums[f"{port}_m_r2"] / n))
    if rms < floor:
        marks[f"{port}_error_meas_pct"] = (
            f"the measured {port} force's RMS ({rms:.3g} N at the device) is under "
            f"{NOISE_FLOOR:g} times its sensor's noise: nothing was held to compare with")
        return float("nan")
    return 100.0 * float(np.sqrt(sums[f"{port}_m_e2"] / sums[f"{port}_m_r2"]))


def _teleop_summary(sums: dict[str, float], n_win: int, n_all: int, n_slip: int, finite: bool,
                    ports: dict[str, dict[str, float]], steps: tuple[float, float, float],
                    floors: dict[str, float]) -> dict[str, Any]:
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
    marks: dict[str, str] = {}
    meas = {f"{p}_error_meas_pct": _meas_error(sums, p, floors[p], marks) for p in floors}
    out = {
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
        **meas,
        "faded_fraction": sums["faded_n"] / n_win if n_win else float("nan"),
        "object_gripped_fraction": sums["gripped_n"] / n_win if n_win else float("nan"),
        "object_force_max_N": sums["F_max"] if np.isfinite(sums["F_max"]) else float("nan"),
        "object_penetration_max_mm": 1e3 * sums["x_max"] if np.isfinite(sums["x_max"])
        else float("nan"),
    }
    if marks:
        out[NOT_MEANINGFUL] = marks
    return out


def _measured_sums(sums: dict[str, float], blk: NDArray[np.float64], sc: Scenario,
                   win: NDArray[np.bool_], F_r: NDArray[np.float64],
                   f_r: NDArray[np.float64], floors: dict[str, float]) -> None:
    """Add a block's rendered-against-measured sums (window ``win``, finite samples only) and
    its largest measured finger force and true penetration to ``sums``."""
    F_m, f_m = measured_forces(blk, _NAMES, sc)
    ok = win & np.isfinite(F_m) & np.isfinite(F_r)
    sums["grip_m_e2"] += float(np.sum((F_r - F_m)[ok] ** 2))
    sums["grip_m_r2"] += float(np.sum(F_m[ok] ** 2))
    sums["grip_m_n"] += float(ok.sum())
    okh = win & np.all(np.isfinite(f_m), axis=1) & np.all(np.isfinite(f_r), axis=1)
    sums["hand_m_e2"] += float(np.sum(np.sum((f_r - f_m)[okh] ** 2, axis=1)))
    sums["hand_m_r2"] += float(np.sum(np.sum(f_m[okh] ** 2, axis=1)))
    sums["hand_m_n"] += float(okh.sum())
    fade = blk[:, _NAMES.index("fade_gain_render")][win]
    sums["faded_n"] += float(np.sum(~(fade >= 0.999)))  # faded, or nothing rendered (NaN)
    F1 = blk[:, _NAMES.index("F1_meas")]
    sums["gripped_n"] += float(np.sum(F1[win] * (1.0 / sc.operator_side.grip_force_scale)
                                      > floors["grip"]))
    x1 = blk[:, _NAMES.index("x1_true")]
    sums["F_max"] = max(sums["F_max"], float(np.max(F1[np.isfinite(F1)], initial=-np.inf)))
    sums["x_max"] = max(sums["x_max"], float(np.max(x1[np.isfinite(x1)], initial=-np.inf)))


def teleop_metrics(record: Any, columns: tuple[str, ...] | None, sc: Scenario,
                   t_from: float = 0.0, truth: dict[str, float] | None = None) -> dict[str, Any]:
    """Transparency from ``t_from`` [s] on, stability and force jumps over the whole run.
    ``record``: an array (N, len(columns)) or a :class:`~mmtele.analysis.source.RecordSource`,
    read a block at a time. ``truth``: the contact's parameters where the record has none
    (:func:`environment_forces`)."""
    from mmtele.analysis.source import ArraySource, RecordSource

    src = record if isinstance(record, RecordSource) else ArraySource(record, columns or ())
    if src.n_rows == 0:
        raise ValueError("an empty record has no teleoperation metrics")
    t_half = 0.5 * float(src.last(["t"])[0])
    sums = dict.fromkeys(("grip_e2", "grip_r2", "hand_e2", "hand_r2", "track2", "grip_m_e2",
                          "grip_m_r2", "grip_m_n", "hand_m_e2", "hand_m_r2", "hand_m_n",
                          "faded_n", "gripped_n"), 0.0)
    sums["F_max"] = sums["x_max"] = -np.inf
    q = np.zeros(len(sc.object.contact.relax))  # a relaxing object's branches, carried
    floors = noise_floors(sc)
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
        F_env, f_env = environment_forces(blk, _NAMES, sc, q, truth)
        F_r = c("F_finger_render")
        f_r = np.column_stack([c(f"f_hand_{ax}_render") for ax in "xyz"])
        _measured_sums(sums, blk, sc, win, F_r, f_r, floors)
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
                           (step_grip, step_hand, pc_final), floors)
