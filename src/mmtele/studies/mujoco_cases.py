"""The estimator study's MuJoCo cases (``mmtele study estimators --mujoco``): mmtele's robust
estimators on a Panda holding a flexcomp block, per object class and noise level, against the
batch least-squares reference of each run (:mod:`mmtele.analysis.reference_fit`).

The cases are the ``mujoco`` part of the study's spec (``studies/specs/estimators.yaml``). Every
case runs the same 30 s protocol after the grasp and the lift: the grip squeezed and
released (3 mm at 0.25 Hz) from 1 s to 16 s, then held; the block carried in 50 mm circles at
0.5 Hz from 18 s to 26 s; at rest after. Windows: ``squeezed`` 5-16 s, ``held`` 20-30 s,
``moving`` 18-26 s, ``rest`` 26-30 s.

Object classes, all on the finer 3 x 3 x 3 block: the soft block (100 kPa), a stiffer one
(400 kPa) and a heavier one (1 kg), each
at the scenario's sensor noise and at four times it; and the soft block with the width estimated
online from a guess 1 mm off. The estimators are ``gauss_newton`` and ``mass_bias`` from 0.5 kg,
at their defaults: the declared noise is the sensor's, and the estimators take the flexcomp's
departure from Hunt-Crossley, the residual, from the data (docs/mujoco.md).

Each target of docs/mujoco.md is measured, never assumed: ``K``, ``n``, ``B`` at the end of the
squeeze against the reference fitted over the squeeze (5-16 s), the force model's error as a
share of the force's variation, the time ``K`` takes to come within 2 % of the reference after
the first squeeze, the mass within 1 % after the first motion and through every motion onset,
the held grip's identifiability flags and its drift at rest, and, for the width case, ``w0``
against the block's width, whether its standard deviation covers its error, and whether it ever
fell below the grip width in contact.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from mmtele.analysis.metrics import convergence_time, variation_error
from mmtele.analysis.summary import Record, compute_metrics
from mmtele.scenario import Scenario
from mmtele.studies import case_scenario, part_of, shipped_spec

CASES: tuple[str, ...] = tuple(part_of(shipped_spec("estimators"), "mujoco")["cases"])
"""The case labels of the spec's ``mujoco`` part (its ``set`` is the protocol, on the finer
block, 3 x 3 x 3 vertices: the coarse one touches each pad along one edge only, pivots on it
and slides 7-8 mm down the pads in the lift, docs/mujoco.md). Change detection is on, at its
default threshold, with its arming rule (:mod:`mmtele.estimation.info_rls`)."""
T_SQUEEZE, T_SQUEEZE_END, T_MOTION = 1.0, 16.0, 18.0


def scenario(label: str) -> Scenario:
    """The scenario of the MuJoCo case ``label``."""
    sc: Scenario = case_scenario("estimators", "mujoco", label)
    return sc


def case_task(sc: Scenario, values: dict[str, Any]) -> dict[str, Any]:
    """The ``estimators.mujoco`` task: one MuJoCo case's figures."""
    from mmtele.backends.mujoco_frames import choose_gl
    from mmtele.extras import require

    require("mujoco", "the study's MuJoCo cases")
    choose_gl()
    from mmtele.simulation.mujoco_run import MujocoSimulation
    from mmtele.sweeps.spec import engine_version

    r = MujocoSimulation(sc, keep=True).run()
    metrics = compute_metrics(r.record, r.columns, sc, r.counters, r.wall_s)
    out = case_figures(sc, Record(r.record, r.columns), metrics)
    out["engine"] = f"MuJoCo {engine_version('mujoco')}"  # the figures change with the engine
    return out


def _at(t: NDArray[np.float64], v: NDArray[np.float64], when: float) -> float:
    i = int(np.searchsorted(t, when, side="right")) - 1
    return float(v[max(i, 0)])


PROFILE_MM = (-0.5, 0.0, 0.5)
"""Offsets [mm] from the free fit's width at which the squeeze's batch fit is taken with the
width fixed: how much the residual and ``K`` change along the width."""


def _width_figures(sc: Scenario, src: Any, rec: Record, ref: dict[str, Any],
                   flags: NDArray[np.float64]) -> dict[str, Any]:
    """With the width estimated: the reference with the width free, the estimate's final
    error and deviation, and how honestly its deviation covers its error after the first
    second of contact."""
    out_w: dict[str, Any] = {}
    t = rec("t")
    from mmtele.analysis.reference_fit import fit_reference, fit_reference_with_width

    free = fit_reference_with_width(src, sc.object.width, sc.dt, (5.0, T_SQUEEZE_END))
    out_w["reference_w0_free"] = {p: free[p] for p in ("w0", "w0_se", "K", "n", "rms_N")}
    out_w["reference_rms_N"] = ref["rms_N"]
    w0 = rec("w0_hat")
    err = w0 - sc.object.width
    contact = rec("F1_true") > 0.5
    out_w["w0_final_error_mm"] = float(1e3 * err[-1])
    out_w["w0_final_std_mm"] = float(1e3 * rec("w0_std_hat")[-1])
    w0_flagged = (np.nan_to_num(flags, nan=0.0).astype(int) >> 3) & 1 == 1
    out_w["w0_flagged_share"] = float(np.mean(w0_flagged))
    out_w["w0_flagged_uncovered_ticks"] = int(np.sum(
        w0_flagged & (np.abs(err) > 2.0 * rec("w0_std_hat"))))
    out_w["w0_below_grip_in_contact_ticks"] = int(np.sum(contact & (w0 < rec("w_true"))))
    touched = np.flatnonzero(contact)
    late = (t >= t[touched[0]] + 1.0) if touched.size else np.zeros(t.size, bool)
    out_w["w0_worst_error_after_1s_mm"] = (float(1e3 * np.max(np.abs(err[late])))
                                           if late.any() else math.nan)
    std = rec("w0_std_hat")
    out_w["w0_within_3sigma_share"] = (float(np.mean(np.abs(err[late]) <= 3.0 * std[late]))
                                       if late.any() else math.nan)
    out_w["predicted_zero_in_contact_ticks"] = int(np.sum(contact & (rec("F1_hat") <= 0.0)))
    # what the squeeze's data say of the width: the free fit over each of its windows
    wins = [fit_reference_with_width(src, sc.object.width, sc.dt, w) for w in CONTACT_WINDOWS]
    out_w["w0_windows"] = [{"window": list(w), "w0_mm": 1e3 * r["w0"], "w0_se_mm": 1e3 * r["w0_se"],
                            "K": r["K"], "n": r["n"]}
                           for w, r in zip(CONTACT_WINDOWS, wins, strict=True)]
    w0s = [r["w0"] for r in wins]
    out_w["w0_window_spread_mm"] = float(1e3 * (max(w0s) - min(w0s)))
    out_w["w0_window_se_mm"] = float(1e3 * max(r["w0_se"] for r in wins))
    # and along the width: the fit at the free fit's width and half a millimetre either side
    if math.isfinite(free["w0"]):
        prof = [fit_reference(src, free["w0"] + 1e-3 * d, sc.dt, (5.0, T_SQUEEZE_END))
                for d in PROFILE_MM]
        out_w["w0_profile"] = [{"offset_mm": d, "rms_N": r["rms_N"], "K": r["K"], "n": r["n"]}
                               for d, r in zip(PROFILE_MM, prof, strict=True)]
        rms = [r["rms_N"] for r in prof]
        Ks = [r["K"] for r in prof]
        out_w["w0_profile_rms_rise_pct"] = float(100.0 * (max(rms) / min(rms) - 1.0))
        out_w["w0_profile_K_ratio"] = float(max(Ks) / min(Ks))
        out_w["residual_over_noise"] = float(free["rms_N"] / sc.sensors.finger_force.noise)
    return out_w


def case_figures(sc: Scenario, rec: Record, metrics: dict[str, Any]) -> dict[str, Any]:
    """One case's targets, measured; ``K``, ``B``, ``n`` against the reference fitted over the
    squeeze (the held grip after it determines none of them)."""
    from mmtele.analysis.reference_fit import fit_reference
    from mmtele.analysis.source import ArraySource

    src = ArraySource(np.column_stack([rec("t"), rec("F1_true"), rec("w_true")]),
                      ("t", "F1_true", "w_true"))
    from mmtele.analysis.reference_fit import WELL_FITTED

    ref = fit_reference(src, sc.object.width, sc.dt, (5.0, T_SQUEEZE_END))
    t = rec("t")
    out: dict[str, Any] = {"reference": {p: ref[p] for p in ("K", "B", "n", "explained_pct")},
                           "reference_whole_run": {p: metrics["reference"][p]
                                                   for p in ("K", "B", "n")}}
    rel = ref["K_se"] / ref["K"] if ref["K"] > 0 else math.inf
    out["reference_determined"] = bool(rel <= WELL_FITTED)
    sq = (t >= 5.0) & (t < T_SQUEEZE_END)
    out["force_error_of_variation_pct"] = variation_error(rec("F1_true")[sq], rec("F1_hat")[sq])
    if not out["reference_determined"]:  # a held grip: the fit is any point of the ridge
        out["not_meaningful"] = (f"the window 5-{T_SQUEEZE_END:g} s determines no reference "
                                 f"(K's relative standard error {rel:.3g}, past {WELL_FITTED:g}): "
                                 "K, n, B errors and their convergence are not meaningful")
        for k in ("K_error_pct", "n_error_pct", "B_error_pct", "K_within_2pct_after_squeeze_s",
                  "K_error_vs_memory_pct", "n_error_vs_memory_pct", "B_error_vs_memory_pct",
                  "K_within_2pct_of_memory_s", "contact_K_change_pct"):
            out[k] = math.nan
    else:
        for p in ("K", "n", "B"):
            v = _at(t, rec(f"{p}_hat"), T_SQUEEZE_END)
            out[f"{p}_error_pct"] = 100.0 * (v - ref[p]) / abs(ref[p])
        after = t >= T_SQUEEZE
        out["K_within_2pct_after_squeeze_s"] = convergence_time(
            t[after & (t < T_SQUEEZE_END)], rec("K_hat")[after & (t < T_SQUEEZE_END)],
            float(ref["K"]), 0.02, T_SQUEEZE)
        out.update(memory_figures(sc, src, t, rec))
    m = rec("m_x_hat")
    mass = sc.object.mass
    moving = (t >= T_MOTION) & (t < 26.0)
    out["mass_within_1pct_after_motion_s"] = convergence_time(t[moving], m[moving], mass, 0.01,
                                                              T_MOTION)
    out["mass_worst_error_moving_pct"] = float(np.max(np.abs(m[moving] - mass)) / mass * 100.0)
    # the mass's bit in the inertial flags: never set while the mass is outside its band
    m_flag = (np.nan_to_num(rec("inert_flags_hat"), nan=0.0).astype(int) & 1) == 1
    since = t >= T_MOTION
    out["mass_flagged_share_moving"] = float(np.mean(m_flag[moving]))
    out["mass_flagged_outside_1pct_ticks"] = int(np.sum(
        m_flag & since & (np.abs(m - mass) > 0.01 * mass)))
    flags = rec("flex_flags_hat")
    held = (t >= 20.0) & np.isfinite(flags)
    fi = flags[held].astype(int)
    out["held_identifiable"] = {p: float(np.mean((fi >> b) & 1)) for b, p in
                                enumerate(("K", "B", "n"))}
    rest = t >= 26.0
    out["held_drift_pct"] = {p: float(100.0 * np.ptp(rec(f"{p}_hat")[rest])
                                      / abs(np.median(rec(f"{p}_hat")[rest])))
                             for p in ("K", "B", "n")}
    if sc.estimation.flexible.refine_width:
        out.update(_width_figures(sc, src, rec, ref, flags))
    out["slip_fraction"] = metrics["tracking"]["slip_fraction"]
    counters = metrics.get("counters", {})
    out["lift_slide_mm"] = counters.get("lift_slide_mm")
    out["resets"] = {"flexible": counters.get("flexible_resets"),
                     "inertial": counters.get("inertial_resets")}
    out["wall_s"] = metrics.get("wall_s")
    return out


CHECK_EVERY = 0.5
"""The memory-matched reference is fitted at every this many seconds of the squeeze [s]."""
CONTACT_WINDOWS = ((4.0, 8.0), (8.0, 12.0), (12.0, 16.0))
"""The squeeze's windows [s] over which the contact's own reference is fitted, one squeeze
period each, to show whether the contact held still while it was squeezed."""


def memory_figures(sc: Scenario, src: Any, t: NDArray[np.float64], rec: Record) -> dict[str, Any]:
    """The estimate against the best its own memory allows: the batch reference weighted by the
    estimator's forgetting, fitted at the squeeze's end and every :data:`CHECK_EVERY` of it, and
    the contact's own reference over each of :data:`CONTACT_WINDOWS`. A contact that changes
    while squeezed (a stiffer flexcomp's apparent ``K`` fell threefold in 12 s) has no one
    reference: against the squeeze's, a windowed estimator misses by the change; against the
    memory-matched one, by its own error only."""
    from mmtele.analysis.reference_fit import fit_reference

    lam = sc.estimation.flexible.forgetting
    w0 = sc.object.width
    mem = fit_reference(src, w0, sc.dt, (0.0, T_SQUEEZE_END), lam)
    out: dict[str, Any] = {"reference_memory": {p: mem[p] for p in ("K", "B", "n", "K_se")}}
    for p in ("K", "n", "B"):
        v = _at(t, rec(f"{p}_hat"), T_SQUEEZE_END)
        out[f"{p}_error_vs_memory_pct"] = 100.0 * (v - mem[p]) / abs(mem[p])
    checks = np.arange(T_SQUEEZE + CHECK_EVERY, T_SQUEEZE_END + 1e-9, CHECK_EVERY)
    errs = []
    for c in checks:
        r = fit_reference(src, w0, sc.dt, (0.0, float(c)), lam)
        errs.append(abs(_at(t, rec("K_hat"), float(c)) - r["K"]) / r["K"])
    out["K_memory_checks"] = [[float(c), 100.0 * float(e)] for c, e in zip(checks, errs,
                                                                          strict=True)]
    out["K_within_2pct_of_memory_s"] = convergence_time(checks, 1.0 + np.array(errs), 1.0, 0.02,
                                                        T_SQUEEZE)
    wins = [fit_reference(src, w0, sc.dt, w) for w in CONTACT_WINDOWS]
    out["contact_windows"] = [{"window": list(w), "K": r["K"], "K_se": r["K_se"], "n": r["n"]}
                              for w, r in zip(CONTACT_WINDOWS, wins, strict=True)]
    Ks = [r["K"] for r in wins]
    out["contact_K_change_pct"] = float(100.0 * (max(Ks) - min(Ks)) / min(Ks))
    return out


TARGETS = {"K_error_pct": 2.0, "n_error_pct": 2.0, "B_error_pct": 10.0,
           "K_error_vs_memory_pct": 2.0, "n_error_vs_memory_pct": 2.0,
           "force_error_of_variation_pct": 1.0, "K_within_2pct_after_squeeze_s": 5.0,
           "K_within_2pct_of_memory_s": 5.0,
           "mass_within_1pct_after_motion_s": 5.0, "mass_worst_error_moving_pct": 1.0,
           "mass_flagged_outside_1pct_ticks": 0.0}
"""docs/mujoco.md's targets: the bound each figure must stay within (absolute value)."""
HEADS = ("K err %", "n err %", "B err %", "K err vs memory %", "n err vs memory %",
         "force err / variation %", "K to 2 % [s]", "K to 2 % of memory [s]", "m to 1 % [s]",
         "m worst, moving %", "m flagged off by over 1 % [ticks]")
"""The table's headings of :data:`TARGETS`, in its order."""


def _or_dash(v: Any, fmt: str) -> str:
    """``v`` formatted, or a dash where a case has no such figure (the width known)."""
    return "-" if v is None or not math.isfinite(v) else format(v, fmt)


def table_html(cases: dict[str, Any]) -> str:
    """The MuJoCo cases' table for the study's report, each figure marked against its target."""
    import html

    def cell(c: dict[str, Any], key: str) -> str:
        v = c.get(key)
        if v is None or (isinstance(v, float) and not math.isfinite(v)):
            if key.startswith(("K_", "n_", "B_")) and not c.get("reference_determined", True):
                return "<td>not meaningful</td>"
            return "<td class='bad'>not reached</td>" if key.endswith("_s") else "<td>-</td>"
        good = abs(v) <= TARGETS[key]
        return f"<td class='{'good' if good else 'bad'}'>{v:.3g}</td>"

    rows = []
    for label, c in cases.items():
        held = c["held_identifiable"]
        rows.append(
            f"<tr><td>{html.escape(label)}</td>"
            f"<td>{c['reference']['K']:.4g} / {c['reference']['n']:.3g}</td>"
            + "".join(cell(c, k) for k in TARGETS)
            + f"<td>{_or_dash(c.get('contact_K_change_pct'), '.3g')}</td>"
            f"<td>{held['K']:.2f} / {held['n']:.2f}</td>"
            f"<td>{c['held_drift_pct']['K']:.2g} / {c['held_drift_pct']['n']:.2g}</td>"
            f"<td>{_or_dash(c.get('w0_final_error_mm'), '.3g')}</td>"
            f"<td>{_or_dash(c.get('w0_worst_error_after_1s_mm'), '.3g')}</td>"
            f"<td>{_or_dash(c.get('w0_within_3sigma_share'), '.2g')}</td>"
            f"<td>{_or_dash(c.get('w0_flagged_share'), '.2g')}</td>"
            f"<td>{100.0 * c['slip_fraction']:.0f} %</td>"
            f"<td>{c['resets']['flexible']}</td></tr>")
    heads = HEADS
    engines = sorted({str(c.get("engine", "MuJoCo, version not recorded")) for c in
                      cases.values()})
    return ("<h2>On MuJoCo: a Panda holding a flexcomp block</h2><p>gauss_newton / mass_bias "
            "against each run's batch least-squares Hunt-Crossley reference (docs/mujoco.md), "
            f"on {html.escape(', '.join(engines))}. "
            "Targets: " + ", ".join(f"{h} within {TARGETS[k]:g}" for h, k in
                                    zip(heads, TARGETS, strict=True)) + ".</p>"
            "<table><tr><th>case</th><th>reference K / n</th>"
            + "".join(f"<th>{h}</th>" for h in heads)
            + "<th>contact's K over the squeeze, change %</th>"
              "<th>held: K / n identifiable (share)</th><th>rest drift K / n %</th>"
              "<th>w0 error [mm]</th><th>w0 worst after 1 s [mm]</th>"
              "<th>w0 within 3 sd (share)</th><th>w0 flagged (share)</th>"
              "<th>slip past 1 mm</th><th>resets</th></tr>" + "".join(rows) + "</table>"
              "<p>\"memory\": against the batch reference weighted by the estimator's own "
              "forgetting at that time, the best an estimator with its memory can reach; the "
              "contact's K change is the spread of the reference over the squeeze's three "
              "4 s windows.</p>")


__all__ = ["CASES", "HEADS", "TARGETS", "case_figures", "case_task", "memory_figures", "scenario",
           "table_html"]
