"""``mmtele study estimators``: every estimator on every case, against the truth, the Cramer-Rao
bound, outside reference implementations and the thesis.

The study is the sweep spec ``studies/specs/estimators.yaml``: its runs go to Dask together
(a local cluster, or ``--scheduler``), each computing its figures on its worker (the tasks
below), and the report is written from their records. Running it again into the same folder
resumes: only what is not done runs.

Cases (each a shipped scenario, some with overrides): the thesis experiment with the grip held
(``paper``), with the grip squeezed (``paper-squeeze``), a noise sweep on the squeeze (every
sensor's noise times 0.5, 2 and 4), a wrist-sensor bias, a step of the object's stiffness
(``paper-stiffness-step``) and a heavier object (``paper-heavy``). Every method starts from the
same guess: the thesis's ``K = 50``, ``B = 5``, ``n = 1.3`` and ``m = 0.5 kg`` (the thesis's own
mass guess was the true mass, which would make convergence trivial).

Methods (flexible / inertial): ``thesis`` / ``thesis`` (the baseline), ``gauss_newton`` /
``mass_bias``, ``double_stage`` / ``mass_bias`` and ``kelvin_voigt`` / ``mass_bias``; the
inertial figures of ``mass_bias`` come from the Gauss-Newton run (the two sub-models' estimators
are independent).

Efficiency: ``seeds`` runs of ``paper-squeeze`` without forgetting (so every estimator uses all
the data, as the bound does) give the spread of the final estimates; efficiency is
``CRLB / variance``.

References: padasip's ``FilterRLS`` and statsmodels' ``RecursiveLS`` run on the same filtered
data as our RLS for the linear regressions (inertial per axis, Kelvin-Voigt, the thesis's
log-linear model), with batch least squares as the arbiter.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from mmtele.analysis.crlb import flexible_crlb, inertial_axis_crlb, inertial_crlb
from mmtele.analysis.metrics import convergence_time, window_mask
from mmtele.analysis.summary import THESIS, Record, compute_metrics
from mmtele.analysis.timeseries import write_metrics
from mmtele.estimation.rls import RecursiveLeastSquares
from mmtele.scenario import Scenario
from mmtele.simulation import simulate
from mmtele.studies import Where, part_of, run_study_spec, shipped_spec
from mmtele.sweeps.spec import Run, SweepSpec, spec_from_dict

TRACED = ("grip squeezed", "stiffness step", "grip held")
"""The cases whose estimates the report draws over time (at 50 Hz)."""


def _methods(part: dict[str, Any]) -> list[tuple[str, str]]:
    z = part["zip"][0]
    return list(zip(z["estimation.flexible.method"], z["estimation.inertial.method"],
                    strict=True))


_CASES_PART = part_of(shipped_spec("estimators"), "cases")
METHODS: list[tuple[str, str]] = _methods(_CASES_PART)
"""(flexible, inertial) method pairs, as the spec's ``cases`` part zips them."""
CASES: tuple[str, ...] = tuple(_CASES_PART["cases"])
"""The case labels, in the spec's order."""


def _mass_convergence(t: NDArray[np.float64], m: NDArray[np.float64], truth: float,
                      t0: float, t1: float, band: float = 0.01) -> float:
    """Time from the first motion ``t0`` after which ``m`` stays within ``band`` until the end
    of that first band ``t1``."""
    sel = (t >= t0) & (t <= t1)
    return convergence_time(t[sel], m[sel], truth, band, t0)


def _case_figures(sc: Scenario, rec: Record, metrics: dict[str, Any]) -> dict[str, Any]:
    """The study's figures of one run."""
    t = rec("t")
    flex = metrics["flexible"]
    first = min(sc.operator.motion, key=lambda m: m.start, default=None)
    t0 = first.start if first else 0.0
    t1 = first.start + first.duration if first else float(t[-1])
    m_hat = rec("m_x_hat")
    out: dict[str, Any] = {
        "mass_final_error_pct": 100.0 * (m_hat[-1] - sc.object.mass) / sc.object.mass,
        "mass_convergence_1pct_s": _mass_convergence(t, m_hat, sc.object.mass, t0, t1),
        "inertial_model_error_pct": {w: metrics["inertial"]["x"][w]["model_error_vs_true_pct"]
                                     for w in sc.windows("inertial")},
        "inertial_error_vs_measured_pct": {
            w: metrics["inertial"]["x"][w]["mean_error_vs_measured_pct"]
            for w in sc.windows("inertial")},
        "flexible_model_error_pct": {w: flex[w]["model_error_vs_true_pct"]
                                     for w in sc.windows("flexible")},
        "flexible_error_vs_measured_pct": {w: flex[w]["mean_error_vs_measured_pct"]
                                           for w in sc.windows("flexible")},
        # the share of each force's variation the estimate follows (the run's headline)
        "inertial_variation_followed_pct": {
            w: metrics["inertial"]["x"][w]["variation_explained_vs_measured_pct"]
            for w in sc.windows("inertial")},
        "flexible_variation_followed_pct": {
            w: flex[w]["variation_explained_vs_measured_pct"] for w in sc.windows("flexible")},
        "identifiable_fraction": flex.get("identifiable_fraction"),
        "resets": metrics.get("counters", {}).get("flexible_resets"),
    }
    for p in ("K", "B", "n"):
        truth = rec(f"{p}_true")
        out[f"{p}_final_error_pct"] = 100.0 * (rec(f"{p}_hat")[-1] - truth[-1]) / truth[-1]
        out[f"{p}_convergence_2pct_s"] = convergence_time(t, rec(f"{p}_hat"), float(truth[-1]),
                                                          0.02, 0.0)
        last = window_mask(t, t[-1] - 60.0, t[-1] + 1.0)  # the last minute
        v = rec(f"{p}_hat")[last]
        with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
            out[f"{p}_drift_last_60s_pct"] = float(100.0 * (np.nanmax(v) - np.nanmin(v))
                                                   / abs(np.nanmedian(v)))
    for i, _ in enumerate(sc.object.changes):
        out[f"change_{i}"] = flex.get(f"change_{i}")
    slow = sc.windows("inertial").get("slow")
    if slow is not None and sc.estimation.inertial.method == "mass_bias":
        # the best mass an estimator with this forgetting can have at the end of the slow band:
        # the bound of the exponentially weighted data, and the model force error it implies
        lam = sc.estimation.inertial.forgetting
        upto = t <= slow[1]
        n_up = int(upto.sum())
        wts = lam ** np.arange(n_up - 1, -1, -1, dtype=float)
        a = np.column_stack([rec(f"a_obj_{ax}_true")[upto] for ax in "xyz"])
        var = inertial_crlb(a, sc.sensors.wrist_wrench.noise[0], bias=sc.estimation.inertial.bias,
                            bias_prior_var=sc.estimation.inertial.P0 * 0.1**2, weights=wts)["m"]
        var_all = inertial_crlb(a, sc.sensors.wrist_wrench.noise[0],
                                bias=sc.estimation.inertial.bias,
                                bias_prior_var=sc.estimation.inertial.P0 * 0.1**2)["m"]
        out["mass_std_bound_end_of_slow_band_pct"] = 100.0 * math.sqrt(var) / sc.object.mass
        # mean |dm| / m for a Gaussian error: sqrt(2 / pi) std / m
        out["inertial_model_error_bound_slow_pct"] = (
            100.0 * math.sqrt(2.0 / math.pi) * math.sqrt(var) / sc.object.mass)
        out["inertial_model_error_bound_all_data_slow_pct"] = (
            100.0 * math.sqrt(2.0 / math.pi) * math.sqrt(var_all) / sc.object.mass)
    rest = window_mask(t, 0.0, t0) if t0 > 0 else np.zeros_like(t, dtype=bool)
    if rest.any():
        v = m_hat[rest]
        out["mass_drift_first_rest_pct"] = float(100.0 * (v.max() - v.min()) / sc.object.mass)
    return out


def case_task(sc: Scenario, values: dict[str, Any]) -> dict[str, Any]:
    """The ``estimators.case`` task: one estimator pair on one case, the study's figures (and,
    for :data:`TRACED` cases, the estimates at 50 Hz)."""
    r = simulate(sc).run()
    metrics = compute_metrics(r.record, r.columns, sc, r.counters, r.wall_s)
    rec = Record(r.record, r.columns)
    out = _case_figures(sc, rec, metrics)
    if values.get("case") in TRACED:
        keep = slice(None, None, 20)  # 50 Hz is plenty for the figures
        out["traces"] = {name: rec(name)[keep].tolist()
                         for name in ("t", "K_hat", "n_hat", "B_hat", "m_x_hat", "K_true")}
    return out


def efficiency_task(sc: Scenario, values: dict[str, Any]) -> dict[str, Any]:
    """The ``estimators.efficiency`` task: one seed's final estimates, and the Cramer-Rao bound
    of its data (the study takes the first seed's)."""
    r = simulate(sc).run()
    rec = Record(r.record, r.columns)
    finals = {p: float(rec(f"{p}_hat")[-1]) for p in ("K", "B", "n")}
    finals["m"] = float(rec("m_x_hat")[-1])
    c = sc.object.contact
    a = np.column_stack([rec(f"a_obj_{ax}_true") for ax in "xyz"])
    fb = flexible_crlb(rec("x1_true"), rec("x1dot_true"), c.K, c.B, c.n,
                       sc.sensors.finger_force.noise)
    sig_w = sc.sensors.wrist_wrench.noise[0]
    # the mass_bias estimator's prior on each bias: P0 times its 0.1 N scale squared
    prior = sc.estimation.inertial.P0 * 0.1**2
    bound = {**{k: float(v) for k, v in fb.items()},
             "m": float(inertial_crlb(a, sig_w, bias=True, bias_prior_var=prior)["m"]),
             "m_no_prior": float(inertial_crlb(a, sig_w, bias=True)["m"]),
             "m_axis_x": float(inertial_axis_crlb(a[:, 0], 0.0, sig_w))}
    truth = {"K": c.K, "B": c.B, "n": c.n, "m": sc.object.mass}
    return {"finals": finals, "bound": bound, "truth": truth}


def _efficiency(runs: list[tuple[Run, dict[str, Any]]]) -> dict[str, Any]:
    """Spread of the final estimates over seeds, without forgetting, against the bound."""
    out: dict[str, Any] = {}
    bound: dict[str, float] | None = None
    by_method: dict[str, list[dict[str, Any]]] = {}
    for run, fig in sorted(runs, key=lambda rf: rf[0].seed):
        name = (f"{run.values['estimation.flexible.method']}/"
                f"{run.values['estimation.inertial.method']}")
        by_method.setdefault(name, []).append(fig)
    if not by_method:
        return out
    first = next(iter(by_method.values()))[0]
    bound, truth = first["bound"], first["truth"]
    for name, figs in by_method.items():
        inert = name.split("/")[1]
        res = {}
        for p in ("K", "B", "n", "m"):
            arr = np.array([f["finals"][p] for f in figs])
            var = float(np.var(arr, ddof=1)) if arr.size > 1 else float("nan")
            crlb = bound["m_axis_x"] if (p == "m" and inert == "thesis") else bound[p]
            res[p] = {"mean": float(arr.mean()), "bias_pct": 100.0 * (arr.mean() - truth[p])
                      / truth[p], "std": math.sqrt(var) if var == var else float("nan"),
                      "crlb_std": math.sqrt(crlb),
                      "efficiency": crlb / var if var > 0 and arr.size >= MIN_EFFICIENCY_SEEDS
                      else float("nan"), "seeds": int(arr.size),
                      "min_seeds": MIN_EFFICIENCY_SEEDS,
                      # a variance from n seeds is known to about sqrt(2 / (n - 1))
                      "efficiency_rel_uncertainty": math.sqrt(2.0 / max(arr.size - 1, 1))}
        out[name] = res
    out["bound_notes"] = {
        "m_no_prior_std": math.sqrt(bound["m_no_prior"]),
        "note": "mass_bias carries a prior on each bias (std 0.1 N at P0 = 1); its bound "
                "is the Bayesian one with that prior. Without it m and b_z are told apart "
                "by the horizontal motion alone."}
    return out


def references_task(sc: Scenario, values: dict[str, Any]) -> dict[str, Any]:
    """The ``estimators.references`` task: our RLS, padasip and statsmodels on the same
    filtered data, against batch least squares."""
    r = simulate(sc).run()
    rec = Record(r.record, r.columns)
    x, xdot, F = rec("x_filt"), rec("xdot_filt"), rec("F1_filt")
    ok = (x > 0) & (F > 0)
    problems = {
        "inertial, x axis: F = m a": (rec("a_ee_x_filt")[:, None], rec("f_wrist_x_filt")),
        "Kelvin-Voigt: F = k x + b xdot": (np.column_stack([x, xdot])[ok], F[ok]),
        "thesis log-linear: ln F = ln K + (B/K) xdot + n ln x": (
            np.column_stack([np.ones(ok.sum()), xdot[ok], np.log(x[ok])]), np.log(F[ok])),
    }
    out: dict[str, Any] = {}
    for name, (Phi, y) in problems.items():
        Phi = np.ascontiguousarray(Phi, dtype=float)
        batch, *_ = np.linalg.lstsq(Phi, y, rcond=None)
        ours = RecursiveLeastSquares(np.zeros(Phi.shape[1]), P0=1e8, lam=1.0)
        t0 = time.perf_counter()
        for k in range(y.size):
            ours.update(Phi[k], y[k])
        entry: dict[str, Any] = {"batch": batch.tolist(), "mmtele": ours.theta.tolist(),
                                 "mmtele_s": time.perf_counter() - t0}
        try:
            import padasip as pa

            f = pa.filters.FilterRLS(Phi.shape[1], mu=1.0, eps=1e-8, w="zeros")
            t0 = time.perf_counter()
            for k in range(y.size):
                f.adapt(y[k], Phi[k])
            entry["padasip"] = np.asarray(f.w).tolist()
            entry["padasip_s"] = time.perf_counter() - t0
        except ImportError:
            entry["padasip"] = None
        try:
            import warnings

            from statsmodels.regression.recursive_ls import RecursiveLS

            t0 = time.perf_counter()
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                res = RecursiveLS(y, Phi).fit()
            entry["statsmodels"] = np.asarray(res.params).tolist()
            entry["statsmodels_s"] = time.perf_counter() - t0
        except ImportError:
            entry["statsmodels"] = None
        for impl in ("mmtele", "padasip", "statsmodels"):
            if entry.get(impl) is not None:
                diff = np.abs(np.array(entry[impl]) - batch) / np.maximum(np.abs(batch), 1e-12)
                entry[f"{impl}_max_rel_diff"] = float(diff.max())
        out[name] = entry
    return out


QUICK_CASES = ("grip held", "grip squeezed")
QUICK_METHODS = METHODS[:2]
"""``--quick``: two cases (held, squeezed), the thesis's estimators and the recommended ones,
no efficiency runs and no comparison with padasip and statsmodels (a smoke run)."""

MIN_EFFICIENCY_SEEDS = 8
"""Fewer seeds give a variance known to worse than +-50 % (its relative uncertainty is
``sqrt(2 / (n - 1))``): the efficiency is then reported as not estimated."""


def study_spec(seeds: int = 16, quick: bool = False, cases_run: tuple[str, ...] | None = None,
               methods_run: list[tuple[str, str]] | None = None,
               references: bool | None = None, mujoco: bool = False) -> SweepSpec:
    """The shipped spec, with the parts and runs a :func:`run_study` call selects."""
    data = shipped_spec("estimators")
    methods = methods_run or (QUICK_METHODS if quick else METHODS)
    wanted = cases_run or (QUICK_CASES if quick else CASES)
    parts = []
    cases = part_of(data, "cases")
    cases["cases"] = {k: v for k, v in cases["cases"].items() if k in wanted}
    cases["zip"] = [{"estimation.flexible.method": [f for f, _ in methods],
                     "estimation.inertial.method": [i for _, i in methods]}]
    if cases["cases"]:
        parts.append(cases)
    if seeds and not quick:
        eff = part_of(data, "efficiency")
        eff["seeds"] = list(range(1, seeds + 1))
        parts.append(eff)
    if references if references is not None else not quick:
        parts.append(part_of(data, "references"))
    if mujoco:
        from mmtele.extras import require

        require("mujoco", "the study's MuJoCo cases")
        mj = part_of(data, "mujoco")
        if quick:
            mj["cases"] = {k: v for k, v in mj["cases"].items() if k in MUJOCO_QUICK}
        parts.append(mj)
    order = [p["name"] for p in data["parts"]]  # the spec's: its longest run first
    data["parts"] = sorted(parts, key=lambda p: order.index(p["name"]))
    return spec_from_dict(data, "study estimators")


MUJOCO_QUICK = ("soft",)
"""``--quick --mujoco``: the soft block alone."""


def run_study(out_dir: Path, seeds: int = 16, progress: Callable[[str], None] | None = None,
              report: bool = True, quick: bool = False, cases_run: tuple[str, ...] | None = None,
              methods_run: list[tuple[str, str]] | None = None,
              references: bool | None = None, mujoco: bool = False,
              where: Where | None = None) -> dict[str, Any]:
    """Run the study into ``out_dir`` on Dask (``where``: a local cluster by default); returns
    its results. ``quick``: :data:`QUICK_CASES` with
    :data:`QUICK_METHODS`, no efficiency runs and no references, a smoke run. ``cases_run``,
    ``methods_run`` and ``references`` choose otherwise (the tests' selection). ``mujoco``: also
    the MuJoCo cases (:mod:`mmtele.studies.mujoco_cases`; the mujoco extra, a few minutes)."""
    spec = study_spec(seeds, quick, cases_run, methods_run, references, mujoco)
    t_start = time.perf_counter()
    done, info = run_study_spec(spec, out_dir, progress, where)
    cases: dict[str, Any] = {}
    traces: dict[str, dict[str, Any]] = {}
    for run, fig in done:
        if run.values["part"] != "cases":
            continue
        label = run.values["case"]
        name = f"{run.values['estimation.flexible.method']}/" \
               f"{run.values['estimation.inertial.method']}"
        fig = dict(fig)
        tr = fig.pop("traces", None)
        cases.setdefault(label, {})[name] = fig
        if tr is not None:
            traces.setdefault(label, {})[name] = {k: np.asarray(v, dtype=float)
                                                  for k, v in tr.items()}
    eff = [(r, f) for r, f in done if r.values["part"] == "efficiency"]
    refs = [f for r, f in done if r.values["part"] == "references"]
    results: dict[str, Any] = {
        "cases": cases,
        "efficiency": _efficiency(eff),
        "references": refs[0] if refs else {},
        "thesis": THESIS,
        "seeds": len({r.seed for r, _ in eff}),
    }
    mj = {r.values["case"]: f for r, f in done if r.values["part"] == "mujoco"}
    if mj:
        results["mujoco"] = mj
    results["wall_s"] = time.perf_counter() - t_start  # this invocation's
    results["runs"] = info
    write_metrics(out_dir / "study.json", results)
    if report:
        from mmtele.studies.estimators_report import write_study_report

        write_study_report(out_dir, results, traces)
    return results


def summary_lines(results: dict[str, Any]) -> list[str]:
    """The headline table for the terminal."""
    lines = [f"{'':44s}{'error at the end':^36s}{'variation followed':^20s}",
             f"{'case':16s}{'method':28s}{'K':>9s}{'n':>9s}{'B':>9s}"
             f"{'m':>9s}{'flex':>10s}{'inert':>10s}"]
    for label, methods in results["cases"].items():
        for name, v in methods.items():
            fv = v["flexible_variation_followed_pct"]
            iv = v["inertial_variation_followed_pct"]
            lines.append(
                f"{label:16s}{name:28s}{_p(v['K_final_error_pct'])}{_p(v['n_final_error_pct'])}"
                f"{_p(v['B_final_error_pct'])}{_p(v['mass_final_error_pct'])}"
                f" {_p(fv.get('fast', fv.get('all')))}{_p(iv.get('fast', iv.get('all')))}")
    lines.append("variation followed, fast band: 1 - var(F - F_est) / var(F) against the "
                 "measured force")
    if results.get("mujoco"):
        lines.append(f"{'MuJoCo, against the batch reference':44s}{'K':>9s}{'n':>9s}{'B':>9s}"
                     f"{'m to 1 %':>10s}")
        for label, v in results["mujoco"].items():
            conv = v["mass_within_1pct_after_motion_s"]
            lines.append(f"{label:44s}{_p(v['K_error_pct'])}{_p(v['n_error_pct'])}"
                         f"{_p(v['B_error_pct'])}"
                         + (f"{conv:9.2f}s" if math.isfinite(conv) else f"{'-':>10s}"))
    return lines


def _p(v: Any) -> str:
    if v is None or not isinstance(v, int | float) or not math.isfinite(v):
        return f"{'-':>9s}"
    return f"{v:8.2f}%" if abs(v) < 1e4 else f"{v:8.1e}%"


__all__ = ["CASES", "METHODS", "case_task", "efficiency_task", "references_task", "run_study",
           "study_spec", "summary_lines"]
