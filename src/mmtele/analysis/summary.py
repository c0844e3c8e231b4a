"""A run's metrics (docs/design.md, "Metrics"), computed from its record and scenario.

"Measured" below is what the robot side's estimator sees and what the thesis plotted as measured:
the sensor signal after the robot side's low-pass filters. The raw sensor signal, with its full
white noise, and the simulator's truth are reported beside it.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from mmtele.analysis.felt import felt_metrics
from mmtele.analysis.limits import MAX_WINDOW_TICKS, check_analysable
from mmtele.analysis.metrics import (
    convergence_time,
    drift,
    mean_tracking_error,
    parameter_error,
    relative_error_percentiles,
    variation_error,
    variation_explained,
)
from mmtele.analysis.source import ArraySource, RecordSource
from mmtele.backends.registry import robot_kind
from mmtele.errors import LogFileError
from mmtele.models.contact import CONTACT_HUNT_CROSSLEY, CONTACT_KELVIN_VOIGT, contact_forces
from mmtele.models.inertial import GRAVITY_W
from mmtele.scenario import Scenario

__all__ = ["MAX_WINDOW_TICKS", "THESIS", "Record", "check_analysable", "compute_metrics",
           "first_excitation"]

THESIS = {
    "inertial_error_fast_pct": 2.1,
    "inertial_error_slow_pct": 20.41,
    "flexible_error_fast_pct": 18.0,
    "flexible_error_slow_pct": 7.4,
    "mass_convergence_s": 10.56,
}
"""The thesis's figures (its section 4.2 and Appendix E), all against its measured force."""


class Record:
    """Named access to a run's columns (an array and its column names, or the columns by
    name)."""

    binned = False
    """Set by the report's overview: each column holds stretches' minimum and maximum in turn."""

    def __init__(self, record: NDArray[np.float64] | dict[str, NDArray[np.float64]],
                 columns: tuple[str, ...] = ()) -> None:
        if isinstance(record, dict):
            self.named = record
        else:
            self.named = {name: record[:, i] for i, name in enumerate(columns)}

    def __call__(self, name: str) -> NDArray[np.float64]:
        return self.named[name]


_WINDOW_INERTIAL = tuple(f"{q}_{ax}_{r}" for ax in "xyz" for q, r in (
    ("f_wrist", "hat"), ("f_wrist", "filt"), ("f_wrist", "meas"), ("f_wrist", "true"),
    ("m", "hat"), ("a_ee", "true")))
_WINDOW_FLEXIBLE = ("F1_filt", "F1_meas", "F1_true", "F1_hat", "w0_hat", "w_true", "K_hat",
                    "B_hat", "n_hat", "K_true", "B_true", "n_true")


def _window(src: RecordSource, a: float, b: float, names: tuple[str, ...]) -> Record:
    r0, r1 = src.rows_between(a, b)
    data = src.load(("t", *names), r0, r1)
    return Record({n: data[:, i] for i, n in enumerate(("t", *names))})


class _Converge:
    """The first time, from ``t_start``, after which a value stays within ``ref (1 +- band)``
    to the end, fed a block at a time (:func:`~mmtele.analysis.metrics.convergence_time`)."""

    def __init__(self, ref: float, band: float, t_start: float) -> None:
        self.ref, self.band, self.t_start = ref, band, t_start
        self.seen = False
        self.any_out = False
        self.t_next: float | None = None  # the time after the last sample outside the band
        self.pending = False

    def add(self, t: NDArray[np.float64], v: NDArray[np.float64]) -> None:
        sel = t >= self.t_start
        if not sel.any():
            return
        tt, vv = t[sel], v[sel]
        if self.pending:
            self.t_next, self.pending = float(tt[0]), False
        self.seen = True
        outside = ~(np.abs(vv - self.ref) <= self.band * abs(self.ref))
        if outside.any():
            self.any_out = True
            last = int(np.nonzero(outside)[0][-1])
            if last == tt.size - 1:
                self.t_next, self.pending = None, True
            else:
                self.t_next = float(tt[last + 1])

    def result(self) -> float:
        if not self.seen:
            return float("nan")
        if not self.any_out:
            return 0.0
        if self.pending or self.t_next is None:
            return float("nan")
        return self.t_next - self.t_start


def _errors(ref: dict[str, NDArray[np.float64]], est: NDArray[np.float64]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for label, r in ref.items():
        out[f"mean_error_vs_{label}_pct"] = mean_tracking_error(r, est)
        out[f"variation_error_vs_{label}_pct"] = variation_error(r, est)
        out[f"variation_explained_vs_{label}_pct"] = variation_explained(r, est)
    out["relative_error_vs_measured_pct"] = relative_error_percentiles(ref["measured"], est)
    return out


def _rms(x: NDArray[np.float64]) -> float:
    return float(np.sqrt(np.mean(x**2))) if x.size else float("nan")


def _rms_finite(x: NDArray[np.float64]) -> float:
    """RMS of the finite values; NaN for none."""
    return _rms(x[np.isfinite(x)])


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


PEN_DECIMATE = 10
"""Every this many ticks' penetration is kept for its percentiles (1 % of a run's ticks)."""

BOUND_TOL = 0.01
"""An estimate within this share of its range's width from a bound is at the bound."""


def reference_drift(track: list[dict[str, Any]]) -> dict[str, Any]:
    """How far the contact's own reference moved over the run: the range of ``K`` and ``n``
    over the windows whose fit determines them, and how many there were."""
    good = [w for w in track if w["determined"]]
    if len(good) < 2:
        return {"windows_determined": len(good), "K_window_min": math.nan,
                "K_window_max": math.nan, "n_window_min": math.nan, "n_window_max": math.nan}
    return {"windows_determined": len(good),
            "K_window_min": min(w["K"] for w in good), "K_window_max": max(w["K"] for w in good),
            "n_window_min": min(w["n"] for w in good), "n_window_max": max(w["n"] for w in good)}


def _near_bound(v: NDArray[np.float64], bounds: tuple[float, float] | None) -> int:
    """Ticks at which ``v`` lies within :data:`BOUND_TOL` of the range's width of a bound."""
    if bounds is None:
        return 0
    lo, hi = bounds
    tol = BOUND_TOL * (hi - lo)
    return int(np.sum((v <= lo + tol) | (v >= hi - tol)))


def _excitation_mm(samples: list[NDArray[np.float64]]) -> float:
    """The penetration's excitation [mm]: its 99th less its 1st percentile over the run, the
    range a squeeze sweeps, with single spikes and noise's tails left out."""
    if not samples:
        return float("nan")
    x = np.concatenate(samples)
    return float(1e3 * (np.percentile(x, 99.0) - np.percentile(x, 1.0)))


def first_excitation(sc: Scenario, kind: str) -> float:
    """Start [s] of the first segment that excites a sub-model: ``"motion"`` (inertial) or
    ``"grip"`` (flexible); 0 if there is none (a held grip excites from the start)."""
    segs = sc.operator.motion if kind == "motion" else sc.operator.grip
    return min((s.start for s in segs), default=0.0)


def _with_reference(src: RecordSource, sc: Scenario) -> tuple[RecordSource, Any]:
    """On an engine whose contact is not the estimators' model class (its registry row's
    ``truth: fitted``), the record with its windowed reference as the truth columns, and the
    whole run's fit; else the record as it is and None."""
    if robot_kind(sc).truth != "fitted":
        return src, None
    from mmtele.analysis.reference_fit import WithReference, fit_reference, fit_reference_track

    reference = fit_reference(src, sc.object.width, sc.dt)
    track = fit_reference_track(src, sc.object.width, sc.dt)
    if np.isfinite(reference["K"]):
        src = WithReference(src, reference, track)
        reference["track"] = track
    return src, reference


def _inertial_metrics(src: RecordSource, sc: Scenario, mass: float, t0: float,
                      last: dict[str, float]) -> dict[str, Any]:
    """Per axis: each inertial window's force errors and mass error, and the mass's
    convergence from ``t0`` [s] to the first window's end."""
    g = GRAVITY_W
    inertial: dict[str, Any] = {ax: {} for ax in "xyz"}
    for wname, (a, b) in sc.windows("inertial").items():
        c = _window(src, a, b, _WINDOW_INERTIAL)
        for j, ax in enumerate("xyz"):
            # the model's force at the true state: what a local model with these parameters
            # would render
            f_model = c(f"m_{ax}_hat") * (c(f"a_ee_{ax}_true") - g[j])
            est = c(f"f_wrist_{ax}_hat")
            res = _errors({"measured": c(f"f_wrist_{ax}_filt"), "raw": c(f"f_wrist_{ax}_meas"),
                           "true": c(f"f_wrist_{ax}_true")}, est)
            res["model_error_vs_true_pct"] = mean_tracking_error(c(f"f_wrist_{ax}_true"),
                                                                 f_model)
            res["rms_force_true_N"] = _rms(c(f"f_wrist_{ax}_true"))
            res["residual_rms_N"] = _rms_finite(c(f"f_wrist_{ax}_filt") - est)
            res["mass_error_pct"] = parameter_error(c(f"m_{ax}_hat"), mass)
            inertial[ax][wname] = res
    first = min(sc.windows("inertial").values(), key=lambda w: w[0])
    cm = _window(src, t0, first[1], ("m_x_hat", "m_y_hat", "m_z_hat"))
    for ax in "xyz":
        inertial[ax]["mass_convergence_s"] = convergence_time(
            cm("t"), cm(f"m_{ax}_hat"), mass, sc.analysis.convergence_band, t0)
        inertial[ax]["mass_final_kg"] = float(last[f"m_{ax}_hat"])
    return inertial


def _flexible_windows(src: RecordSource, sc: Scenario) -> dict[str, Any]:
    """Each flexible window's force errors and its parameters' errors, drift and range."""
    model = (CONTACT_KELVIN_VOIGT if sc.estimation.flexible.method == "kelvin_voigt"
             else CONTACT_HUNT_CROSSLEY)
    flexible: dict[str, Any] = {}
    for wname, (a, b) in sc.windows("flexible").items():
        r0, r1 = src.rows_between(a, b)
        p0, p1 = max(r0 - 1, 0), min(r1 + 1, src.n_rows)  # a row each side for the gradient
        data = src.load(("t", *_WINDOW_FLEXIBLE), p0, p1)
        full = {n: data[:, i] for i, n in enumerate(("t", *_WINDOW_FLEXIBLE))}
        w_true = full["w_true"]
        xdot_all = -0.5 * np.gradient(w_true, sc.dt) if w_true.size > 1 else np.zeros_like(
            w_true)
        inner = slice(r0 - p0, r1 - p0)
        c = Record({n: v[inner] for n, v in full.items()})
        x_w = 0.5 * (c("w0_hat") - c("w_true"))
        F1_model = contact_forces(model, x_w, xdot_all[inner], c("K_hat"), c("B_hat"),
                                  c("n_hat"))
        res = _errors({"measured": c("F1_filt"), "raw": c("F1_meas"), "true": c("F1_true")},
                      c("F1_hat"))
        res["model_error_vs_true_pct"] = mean_tracking_error(c("F1_true"), F1_model)
        res["residual_rms_N"] = _rms_finite(c("F1_filt") - c("F1_hat"))
        for p in ("K", "B", "n"):
            res[f"{p}_error_pct"] = _tracked_error(c(f"{p}_hat"), c(f"{p}_true"))
            res[f"{p}_drift_pct"] = drift(c(f"{p}_hat"))
            res[f"{p}_range"] = _range(c(f"{p}_hat"))
        flexible[wname] = res
    return flexible


def _finite_or_nan(v: float) -> float:
    return v if np.isfinite(v) else float("nan")


class _WholeRun:
    """What the whole run gives, read a block at a time: the flexible parameters' convergence
    (and reconvergence after each object change), the penetration, the flags, the rendered
    forces and their steps, the parameters' age, the fade, the passivity observers' energy,
    the tracking, the object's shift and slip."""

    NAMES = ("t", "K_hat", "B_hat", "n_hat", "x_filt", "flex_flags_hat", "F_finger_render",
             "F_finger_raw", "f_hand_x_render", "f_hand_y_render", "f_hand_z_render",
             "param_age_rx", "fade_gain_render", "E_hand_po", "E_finger_po", "p_cmd_x_rx",
             "p_cmd_y_rx", "p_cmd_z_rx", "p_ee_x_true", "p_ee_y_true", "p_ee_z_true", "s_true",
             "slip_true")

    def __init__(self, src: RecordSource, sc: Scenario, last: dict[str, float],
                 t0_flex: float) -> None:
        band = sc.analysis.convergence_band
        self.sc = sc
        self.conv = {p: _Converge(float(last[f"{p}_true"]), band, t0_flex) for p in ("K", "B", "n")}
        self.reconv: list[tuple[int, Any, dict[str, _Converge]]] = []
        for i, ch in enumerate(sc.object.changes):
            r_ch, _ = src.rows_between(ch.at, np.inf)
            at = src.load(("K_true", "B_true", "n_true"), r_ch, r_ch + 1)
            ref = dict(zip(("K", "B", "n"), at[0] if at.shape[0] else [np.nan] * 3,
                           strict=True))
            self.reconv.append((i, ch, {p: _Converge(float(ref[p]), band, ch.at)
                                        for p in ("K", "B", "n") if getattr(ch, p) is not None}))
        self.at_ = {n: i for i, n in enumerate(self.NAMES)}
        self.pen = [np.inf, -np.inf]
        self.flag_n, self.flag_bits, self.flags_ok, self.flags_any = 0, np.zeros(3), True, False
        self.mx = {"finger": -np.inf, "hand": -np.inf, "po_hand": -np.inf, "po_finger": -np.inf,
                   "step_finger": 0.0, "step_hand": 0.0, "shift": -np.inf}
        self.n_clamped = self.n_rows = self.n_slip = self.n_bound = 0
        self.pen_samples: list[NDArray[np.float64]] = []
        self.n_range = (None if sc.estimation.flexible.method == "thesis"
                        else sc.estimation.flexible.n_range)
        self.age_sum, self.age_n, self.fade_min, self.track2 = 0.0, 0, np.inf, 0.0
        self.prev_f: NDArray[np.float64] | None = None
        for blk in src.blocks(self.NAMES):
            self._add(blk)

    def _add(self, blk: NDArray[np.float64]) -> None:
        def col(name: str) -> NDArray[np.float64]:
            return blk[:, self.at_[name]]

        mx = self.mx
        t = col("t")
        for p in ("K", "B", "n"):
            self.conv[p].add(t, col(f"{p}_hat"))
        for _, _, cs in self.reconv:
            for p, cv in cs.items():
                cv.add(t, col(f"{p}_hat"))
        x = col("x_filt")
        self.n_bound += _near_bound(col("n_hat"), self.n_range)
        x = x[np.isfinite(x)]
        if x.size:
            self.pen = [min(self.pen[0], float(x.min())), max(self.pen[1], float(x.max()))]
            self.pen_samples.append(x[::PEN_DECIMATE])
        fl = col("flex_flags_hat")
        fl = fl[np.isfinite(fl)]
        if fl.size:
            self.flags_any = True
            self.flags_ok = self.flags_ok and bool(np.all(fl >= 0))
            fi = fl.astype(int)
            self.flag_bits += [np.sum((fi >> b) & 1) for b in range(3)]
            self.flag_n += fi.size
        f_r = np.column_stack([col(f"f_hand_{ax}_render") for ax in "xyz"])
        F_r = col("F_finger_render")
        mx["finger"] = max(mx["finger"], float(np.nanmax(F_r, initial=-np.inf)))
        mx["hand"] = max(mx["hand"], float(np.nanmax(np.linalg.norm(f_r, axis=1),
                                                     initial=-np.inf)))
        self.n_clamped += int(np.sum(col("F_finger_raw") > self.sc.operator_side.grip_force_limit))
        age = col("param_age_rx")
        self.age_sum += float(np.nansum(age))
        self.age_n += int(np.sum(~np.isnan(age)))
        self.fade_min = min(self.fade_min, float(np.nanmin(col("fade_gain_render"),
                                                           initial=np.inf)))
        mx["po_hand"] = max(mx["po_hand"], float(np.nanmax(col("E_hand_po"), initial=-np.inf)))
        mx["po_finger"] = max(mx["po_finger"], float(np.nanmax(col("E_finger_po"),
                                                               initial=-np.inf)))
        both = np.column_stack([F_r, f_r])  # the steps, across the blocks' seams
        if self.prev_f is not None:
            both = np.vstack([self.prev_f, both])
        d = np.diff(both, axis=0)
        mx["step_finger"] = max(mx["step_finger"], float(np.nanmax(np.abs(d[:, 0]),
                                                                   initial=0.0)))
        mx["step_hand"] = max(mx["step_hand"], float(np.nanmax(np.linalg.norm(d[:, 1:], axis=1),
                                                               initial=0.0)))
        self.prev_f = both[-1:].copy()
        self.track2 += float(np.sum(sum((col(f"p_cmd_{ax}_rx") - col(f"p_ee_{ax}_true")) ** 2
                                        for ax in "xyz")))
        mx["shift"] = max(mx["shift"], float(np.nanmax(np.abs(col("s_true")), initial=-np.inf)))
        self.n_slip += int(np.sum(col("slip_true") > 0.5))
        self.n_rows += t.size

    def flexible(self, flexible: dict[str, Any], last: dict[str, float]) -> None:
        """The whole run's flexible metrics, into ``flexible``."""
        for p in ("K", "B", "n"):
            flexible[f"{p}_convergence_s"] = self.conv[p].result()
            flexible[f"{p}_final"] = float(last[f"{p}_hat"])
        for i, ch, cs in self.reconv:
            flexible[f"change_{i}"] = {"at_s": ch.at, **{f"{p}_reconvergence_s": cv.result()
                                                          for p, cv in cs.items()}}
        flexible["penetration_range_mm"] = ([1e3 * v for v in self.pen]
                                            if np.isfinite(self.pen[0])
                                            else [float("nan"), float("nan")])
        flexible["penetration_excitation_mm"] = _excitation_mm(self.pen_samples)
        for p in ("K", "B", "n"):
            tv = float(last[f"{p}_true"])
            flexible[f"{p}_final_error_pct"] = (
                100.0 * (float(last[f"{p}_hat"]) - tv) / abs(tv)
                if np.isfinite(tv) and tv != 0.0 else float("nan"))
        if self.n_range is not None:
            flexible["n_range"] = list(self.n_range)
            flexible["n_at_bound_fraction"] = self.n_bound / self.n_rows
        if self.flags_any and self.flags_ok:
            flexible["identifiable_fraction"] = {p: float(self.flag_bits[b] / self.flag_n)
                                                 for b, p in enumerate(("K", "B", "n"))}

    def rendered(self, last: dict[str, float]) -> dict[str, Any]:
        mx = self.mx
        return {
            "finger_max_N": _finite_or_nan(mx["finger"]),
            "finger_clamped_fraction": self.n_clamped / self.n_rows,
            "hand_max_N": _finite_or_nan(mx["hand"]),
            "param_age_mean_s": self.age_sum / self.age_n if self.age_n else float("nan"),
            "fade_min": _finite_or_nan(self.fade_min),
            "po_hand_J": {"final": float(last["E_hand_po"]),
                          "max": _finite_or_nan(mx["po_hand"])},
            "po_finger_J": {"final": float(last["E_finger_po"]),
                            "max": _finite_or_nan(mx["po_finger"])},
            # the largest change of a rendered force from one tick to the next
            "max_step_finger_N": mx["step_finger"],
            "max_step_hand_N": mx["step_hand"],
        }

    def tracking(self) -> dict[str, Any]:
        return {
            "ee_tracking_rms_mm": float(1e3 * np.sqrt(self.track2 / self.n_rows)),
            "object_shift_max_mm": float(1e3 * _finite_or_nan(self.mx["shift"])),
            "slip_fraction": self.n_slip / self.n_rows,
        }


def _headline(inertial: dict[str, Any], flexible: dict[str, Any]) -> dict[str, Any]:
    """The figures the console and the report lead with."""
    return {
        "inertial_error_fast_pct": inertial["x"].get("fast", {}).get(
            "mean_error_vs_measured_pct"),
        "inertial_error_slow_pct": inertial["x"].get("slow", {}).get(
            "mean_error_vs_measured_pct"),
        "flexible_error_fast_pct": flexible.get("fast", {}).get("mean_error_vs_measured_pct"),
        "flexible_error_slow_pct": flexible.get("slow", {}).get("mean_error_vs_measured_pct"),
        "mass_convergence_s": inertial["x"]["mass_convergence_s"],
        # the share of the force's variation each estimate follows (metrics.variation_explained)
        **{f"{kind}_explained_{w}_pct": res.get(w, {}).get("variation_explained_vs_measured_pct")
           for kind, res in (("inertial", inertial["x"]), ("flexible", flexible))
           for w in ("fast", "slow")},
    }


FINAL_NAMES = ("t", "m_x_hat", "m_y_hat", "m_z_hat", "K_hat", "B_hat", "n_hat", "K_true",
               "B_true", "n_true", "E_hand_po", "E_finger_po")


def compute_metrics(
    record: NDArray[np.float64] | RecordSource,
    columns: tuple[str, ...] | None,
    sc: Scenario,
    counters: dict[str, Any] | None = None,
    wall_s: float | None = None,
    excitation: dict[str, float] | None = None,
) -> dict[str, Any]:
    """Every metric of the run, as a JSON-ready mapping. ``record``: the record in memory
    (N, len(columns)), or a :class:`~mmtele.analysis.source.RecordSource` (a Parquet file)
    that is read one analysis window, or one block, at a time. ``excitation``: where the
    motion and the grip start [s] (``{"motion": .., "grip": ..}``), for a recording whose
    phases were found in its data (:mod:`mmtele.bag.phases`); by default the scenario's."""
    src = record if isinstance(record, RecordSource) else ArraySource(record, columns or ())
    if src.n_rows == 0:
        raise LogFileError("the record has no rows to analyse")
    src, reference = _with_reference(src, sc)
    starts = excitation or {k: first_excitation(sc, k) for k in ("motion", "grip")}
    last = dict(zip(FINAL_NAMES, src.last(FINAL_NAMES), strict=True))
    # a recording without the simulator's truth columns has no truth of the mass either: the
    # scenario's mass is then only the configuration's, not a measured fact
    has_truth = bool(np.isfinite(last["K_true"]))
    mass = sc.object.mass if has_truth else float("nan")
    inertial = _inertial_metrics(src, sc, mass, starts["motion"], last)
    flexible = _flexible_windows(src, sc)
    whole = _WholeRun(src, sc, last, starts["grip"])
    whole.flexible(flexible, last)
    truth_final = {p: float(last[f"{p}_true"]) for p in ("K", "B", "n")}
    truth_final = {"m_kg": sc.object.mass if has_truth else float("nan"), **truth_final}
    out: dict[str, Any] = {
        "scenario": sc.name,
        "seed": sc.seed,
        "duration_s": sc.duration,
        "estimators": {"flexible": sc.estimation.flexible.method,
                       "inertial": sc.estimation.inertial.method},
        "has_truth": has_truth,
        # the truth at the end, beside the final estimates (NaN where a recording has none)
        "truth_final": {k: (v if np.isfinite(v) else float("nan"))
                        for k, v in truth_final.items()},
        "headline": _headline(inertial, flexible),
        "thesis": THESIS,
        "inertial": inertial,
        "flexible": flexible,
        "rendered": whole.rendered(last),
        "tracking": whole.tracking(),
    }
    if reference is not None:
        out["reference"] = {"kind": "batch least-squares Hunt-Crossley fit over the run",
                            **reference, **reference_drift(reference.get("track", []))}
    from mmtele.analysis.validation import validate

    out["validation"] = validate(src, sc)
    from mmtele.analysis.model_choice import model_metrics

    out.update(model_metrics(src, sc, max(sc.sensors.finger_force.noise, 1e-6)))
    out["felt"] = felt_metrics(src, sc)
    if sc.operator_side.operator == "hand":
        from mmtele.analysis.teleop import teleop_metrics

        t_end = float(last["t"])
        out["teleoperation"] = {"architecture": sc.operator_side.architecture,
                                **teleop_metrics(src, None, sc, min(10.0, 0.25 * t_end))}
    if counters is not None:
        out["counters"] = counters
    if wall_s is not None and wall_s > 0.0:
        out["wall_s"] = wall_s
        out["real_time_factor"] = sc.duration / wall_s
    return out
