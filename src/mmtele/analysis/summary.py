"""A run's metrics (docs/design.md, "Metrics"), computed from its record and scenario.

"Measured" below is what the robot side's estimator sees and what the thesis plotted as measured:
the sensor signal after the robot side's low-pass filters. The raw sensor signal, with its full
white noise, and the simulator's truth are reported beside it.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from mmtele.analysis.metrics import (
    convergence_time,
    drift,
    mean_tracking_error,
    parameter_error,
    relative_error_percentiles,
    window_mask,
)
from mmtele.models.contact import CONTACT_HUNT_CROSSLEY, CONTACT_KELVIN_VOIGT, contact_forces
from mmtele.models.inertial import GRAVITY_W
from mmtele.scenario import Scenario

THESIS = {
    "inertial_error_fast_pct": 2.1,
    "inertial_error_slow_pct": 20.41,
    "flexible_error_fast_pct": 18.0,
    "flexible_error_slow_pct": 7.4,
    "mass_convergence_s": 10.56,
}
"""The thesis's figures (its section 4.2 and Appendix E), all against its measured force."""


class Record:
    """Named access to a run's columns."""

    def __init__(self, record: NDArray[np.float64], columns: tuple[str, ...]) -> None:
        self.record = record
        self.index = {name: i for i, name in enumerate(columns)}

    def __call__(self, name: str) -> NDArray[np.float64]:
        return self.record[:, self.index[name]]


def _errors(ref: dict[str, NDArray[np.float64]], est: NDArray[np.float64]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for label, r in ref.items():
        out[f"mean_error_vs_{label}_pct"] = mean_tracking_error(r, est)
    out["relative_error_vs_measured_pct"] = relative_error_percentiles(ref["measured"], est)
    return out


def _rms(x: NDArray[np.float64]) -> float:
    return float(np.sqrt(np.mean(x**2))) if x.size else float("nan")


def _tracked_error(value: NDArray[np.float64], truth: NDArray[np.float64]) -> dict[str, float]:
    """Relative error [%] of a parameter against a truth that may step: at the end, mean, worst."""
    ok = np.isfinite(value) & np.isfinite(truth) & (truth != 0.0)
    if not ok.any():
        return {"final": float("nan"), "mean_abs": float("nan"), "max_abs": float("nan")}
    with np.errstate(over="ignore", invalid="ignore"):
        rel = 100.0 * (value[ok] - truth[ok]) / np.abs(truth[ok])
    return {"final": float(rel[-1]), "mean_abs": float(np.mean(np.abs(rel))),
            "max_abs": float(np.max(np.abs(rel)))}


def _range(x: NDArray[np.float64]) -> list[float]:
    """``[min, max]`` of the finite values; NaN for none."""
    x = x[np.isfinite(x)]
    return [float(x.min()), float(x.max())] if x.size else [float("nan"), float("nan")]


def first_excitation(sc: Scenario, kind: str) -> float:
    """Start [s] of the first segment that excites a sub-model: ``"motion"`` (inertial) or
    ``"grip"`` (flexible); 0 if there is none (a held grip excites from the start)."""
    segs = sc.operator.motion if kind == "motion" else sc.operator.grip
    return min((s.start for s in segs), default=0.0)


def compute_metrics(
    record: NDArray[np.float64],
    columns: tuple[str, ...],
    sc: Scenario,
    counters: dict[str, Any] | None = None,
    wall_s: float | None = None,
) -> dict[str, Any]:
    """Every metric of the run, as a JSON-ready mapping."""
    c = Record(record, columns)
    t = c("t")
    band = sc.analysis.convergence_band
    t0 = first_excitation(sc, "motion")
    obj = sc.object
    truth = {"K": obj.contact.K, "B": obj.contact.B, "n": obj.contact.n, "m": obj.mass}

    # the model's force at the true state: what a local model with these parameters would render
    g = GRAVITY_W
    f_model = {ax: c(f"m_{ax}_hat") * (c(f"a_ee_{ax}_true") - g[j]) for j, ax in enumerate("xyz")}
    w_true = c("w_true")
    x_w = 0.5 * (c("w0_hat") - w_true)
    xdot_w = -0.5 * np.gradient(w_true, sc.dt) if w_true.size > 1 else np.zeros_like(w_true)
    model = (CONTACT_KELVIN_VOIGT if sc.estimation.flexible.method == "kelvin_voigt"
             else CONTACT_HUNT_CROSSLEY)
    F1_model = contact_forces(model, x_w, xdot_w, c("K_hat"), c("B_hat"), c("n_hat"))
    inertial: dict[str, Any] = {}
    for ax in "xyz":
        per_axis: dict[str, Any] = {}
        for wname, (a, b) in sc.windows("inertial").items():
            m = window_mask(t, a, b)
            est = c(f"f_wrist_{ax}_hat")[m]
            res = _errors({"measured": c(f"f_wrist_{ax}_filt")[m],
                           "raw": c(f"f_wrist_{ax}_meas")[m],
                           "true": c(f"f_wrist_{ax}_true")[m]}, est)
            res["model_error_vs_true_pct"] = mean_tracking_error(c(f"f_wrist_{ax}_true")[m],
                                                                 f_model[ax][m])
            res["rms_force_true_N"] = _rms(c(f"f_wrist_{ax}_true")[m])
            res["mass_error_pct"] = parameter_error(c(f"m_{ax}_hat")[m], truth["m"])
            per_axis[wname] = res
        first = min(sc.windows("inertial").values(), key=lambda w: w[0])
        mm = window_mask(t, t0, first[1])
        per_axis["mass_convergence_s"] = convergence_time(
            t[mm], c(f"m_{ax}_hat")[mm], truth["m"], band, t0)
        per_axis["mass_final_kg"] = float(c(f"m_{ax}_hat")[-1])
        inertial[ax] = per_axis

    flexible: dict[str, Any] = {}
    for wname, (a, b) in sc.windows("flexible").items():
        m = window_mask(t, a, b)
        res = _errors({"measured": c("F1_filt")[m], "raw": c("F1_meas")[m],
                       "true": c("F1_true")[m]}, c("F1_hat")[m])
        res["model_error_vs_true_pct"] = mean_tracking_error(c("F1_true")[m], F1_model[m])
        for p in ("K", "B", "n"):
            res[f"{p}_error_pct"] = _tracked_error(c(f"{p}_hat")[m], c(f"{p}_true")[m])
            res[f"{p}_drift_pct"] = drift(c(f"{p}_hat")[m])
            res[f"{p}_range"] = _range(c(f"{p}_hat")[m])
        flexible[wname] = res
    t0_flex = first_excitation(sc, "grip")
    after = t >= t0_flex
    for p in ("K", "B", "n"):
        flexible[f"{p}_convergence_s"] = convergence_time(t[after], c(f"{p}_hat")[after],
                                                          float(c(f"{p}_true")[-1]), band, t0_flex)
        flexible[f"{p}_final"] = float(c(f"{p}_hat")[-1])
    for i, ch in enumerate(sc.object.changes):
        after_ch = t >= ch.at
        flexible[f"change_{i}"] = {
            "at_s": ch.at,
            **{f"{p}_reconvergence_s": convergence_time(
                t[after_ch], c(f"{p}_hat")[after_ch], float(c(f"{p}_true")[after_ch][0]), band,
                ch.at) for p in ("K", "B", "n") if getattr(ch, p) is not None}}
    flexible["penetration_range_mm"] = [1e3 * v for v in _range(c("x_filt"))]
    flags = c("flex_flags_hat")
    if np.all(flags[np.isfinite(flags)] >= 0) and np.isfinite(flags).any():
        fl = flags[np.isfinite(flags)].astype(int)
        flexible["identifiable_fraction"] = {p: float(np.mean((fl >> b) & 1))
                                             for b, p in enumerate(("K", "B", "n"))}

    rendered = {
        "finger_max_N": float(np.nanmax(c("F_finger_render"))),
        "finger_clamped_fraction": float(np.mean(c("F_finger_raw") > sc.master.grip_force_limit)),
        "hand_max_N": float(np.nanmax(np.linalg.norm(
            np.column_stack([c(f"f_hand_{ax}_render") for ax in "xyz"]), axis=1))),
        "param_age_mean_s": float(np.nanmean(c("param_age_rx"))),
        "fade_min": float(np.nanmin(c("fade_gain_render"))),
        "po_hand_J": {"final": float(c("E_hand_po")[-1]), "max": float(np.nanmax(c("E_hand_po")))},
        "po_finger_J": {"final": float(c("E_finger_po")[-1]),
                        "max": float(np.nanmax(c("E_finger_po")))},
        # the largest change of a rendered force from one tick to the next
        "max_step_finger_N": float(np.nanmax(np.abs(np.diff(c("F_finger_render"))),
                                             initial=0.0)),
        "max_step_hand_N": float(np.nanmax(np.linalg.norm(np.diff(np.column_stack(
            [c(f"f_hand_{ax}_render") for ax in "xyz"]), axis=0), axis=1), initial=0.0)),
    }
    tracking = {
        "ee_tracking_rms_mm": float(1e3 * np.sqrt(np.mean(
            sum((c(f"p_cmd_{ax}_rx") - c(f"p_ee_{ax}_true")) ** 2 for ax in "xyz")))),
        "object_shift_max_mm": float(1e3 * np.nanmax(np.abs(c("s_true")))),
        "slip_fraction": float(np.mean(c("slip_true") > 0.5)),
    }
    headline = {
        "inertial_error_fast_pct": inertial["x"].get("fast", {}).get(
            "mean_error_vs_measured_pct"),
        "inertial_error_slow_pct": inertial["x"].get("slow", {}).get(
            "mean_error_vs_measured_pct"),
        "flexible_error_fast_pct": flexible.get("fast", {}).get("mean_error_vs_measured_pct"),
        "flexible_error_slow_pct": flexible.get("slow", {}).get("mean_error_vs_measured_pct"),
        "mass_convergence_s": inertial["x"]["mass_convergence_s"],
    }
    out: dict[str, Any] = {
        "scenario": sc.name,
        "seed": sc.seed,
        "duration_s": sc.duration,
        "headline": headline,
        "thesis": THESIS,
        "inertial": inertial,
        "flexible": flexible,
        "rendered": rendered,
        "tracking": tracking,
    }
    if sc.master.operator == "hand":
        from mmtele.analysis.teleop import teleop_metrics

        out["teleoperation"] = {"architecture": sc.master.architecture,
                                **teleop_metrics(record, columns, sc, min(10.0, 0.25 * t[-1]))}
    if counters is not None:
        out["counters"] = counters
    if wall_s is not None and wall_s > 0.0:
        out["wall_s"] = wall_s
        out["real_time_factor"] = sc.duration / wall_s
    return out
