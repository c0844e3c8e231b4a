"""Every finding a report or the console states, as a function of a named metric of the run.

A sentence about the run is written only from a :class:`Finding`: the claim it makes, the metric
of ``metrics.json`` it rests on (a dotted path), the figure, the threshold and the verdict. The
thresholds live in :data:`CLAIMS`, one row a claim, so that a reader and a test can check each
sentence against its number. A verdict is ``"yes"`` (the condition holds), ``"no"`` (it does not:
the sentence says the opposite or is left out), ``"borderline"`` (between the two thresholds: the
sentence says so), or ``"unknown"`` (the metric is missing or not meaningful: nothing is said).

Warnings (:func:`run_warnings`) are claims a user must not miss: an estimate at its bound, far
from its truth or its reference, not converged; a declared noise far below the model's residual;
parameter packets the operator side refused; figures that are not meaningful. Each carries a
code, a message and the figure it rests on, in ``metrics.json`` (``warnings``), on the console and
at the top of the report.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from mmtele.analysis.meaningful import guard
from mmtele.analysis.summary import THESIS
from mmtele.backends.registry import robot_kind
from mmtele.scenario import Scenario


@dataclass(frozen=True)
class Claim:
    """One kind of sentence: what it says, the metric it rests on, and its thresholds.

    ``yes``: the condition holds from this figure; ``no``: it fails below (or above, with
    ``above=False``) this one; between the two the claim is borderline."""

    id: str
    says: str
    metric: str
    yes: float
    no: float
    unit: str
    above: bool = True


CLAIMS: tuple[Claim, ...] = (
    Claim("grip_squeezed", "the operator squeezed the grip: the penetration swept a range",
          "flexible.penetration_excitation_mm", 0.5, 0.05, "mm"),
    Claim("follows", "the estimate follows the force's variation",
          "{section}.{window}.variation_explained_vs_measured_pct", 90.0, 50.0, "%"),
    Claim("near_truth", "the final estimate lies near its truth or reference",
          "flexible.{p}_final_error_pct", 5.0, 5.0, "%", above=False),
    Claim("converged", "the estimate converged (stayed within the band to the end)",
          "flexible.{p}_convergence_s", 0.0, 0.0, "s"),
    Claim("mass_near_truth", "the mass estimate stays near the truth in the window",
          "inertial.x.{window}.mass_error_pct.mean_abs", 5.0, 20.0, "%", above=False),
    Claim("closer_to_true", "the estimate is closer to the true force than to the measured one",
          "inertial.x.{window}.mean_error_vs_true_pct", 0.0, 0.0, "%", above=False),
    Claim("felt_follows", "the operator's finger felt the measured finger force's variation",
          "felt.finger.{window}.followed_at_lag_pct", 90.0, 50.0, "%"),
    Claim("felt_nothing", "the operator felt no finger force while the robot held the object",
          "felt.finger_zero_fraction", 0.01, 0.001, "share of held ticks"),
    Claim("at_bound", "an estimate sits at its bound",
          "flexible.n_at_bound_fraction", 0.05, 0.01, "share of ticks"),
    Claim("noise_below_residual",
          "the noise an estimator assumes (estimated from the data, else declared) is far "
          "below the model's residual (a change detector built on it will fire)",
          "{section}.{window}.residual_rms_N", 5.0, 2.0, "residual / noise assumed"),
    Claim("reset_storm", "a change detector disarmed in a storm of resets",
          "counters.{kind}_reset_storms", 1.0, 0.0, "storms"),
    Claim("params_refused", "the operator side refused parameter packets",
          "counters.params_refused", 0.01, 0.0, "share of packets delivered"),
)
"""The claims the project makes about a run, with the metric and the thresholds of each."""

BY_ID = {c.id: c for c in CLAIMS}


@dataclass(frozen=True)
class Finding:
    """A claim applied to one run: the metric's path and figure, and the verdict."""

    claim: str
    metric: str
    value: float | None
    verdict: str

    @property
    def yes(self) -> bool:
        return self.verdict == "yes"

    @property
    def no(self) -> bool:
        return self.verdict == "no"

    def as_dict(self) -> dict[str, Any]:
        c = BY_ID[self.claim]
        return {"claim": self.claim, "says": c.says, "metric": self.metric, "value": self.value,
                "threshold": {"yes": c.yes, "no": c.no, "unit": c.unit,
                              "direction": "at least" if c.above else "at most"},
                "verdict": self.verdict}


def _get(metrics: dict[str, Any], path: str) -> Any:
    node: Any = metrics
    for part in path.split("."):
        if not isinstance(node, dict) or part not in node:
            return None
        node = node[part]
    return node


def _finite(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)


def judge(claim_id: str, value: Any, metric: str) -> Finding:
    """The verdict of a claim on a figure."""
    c = BY_ID[claim_id]
    if not _finite(value):
        return Finding(claim_id, metric, None, "unknown")
    v = float(value)
    if c.above:
        verdict = "yes" if v >= c.yes else "no" if v < c.no or c.no == c.yes else "borderline"
    else:
        verdict = "yes" if v <= c.yes else "no" if v > c.no or c.no == c.yes else "borderline"
    return Finding(claim_id, metric, v, verdict)


def finding(metrics: dict[str, Any], claim_id: str, **where: str) -> Finding:
    """The claim ``claim_id`` on this run's metric (``where`` names the path's section, window or
    parameter)."""
    c = BY_ID[claim_id]
    path = c.metric.format(**where)
    value = _get(metrics, path)
    if claim_id == "near_truth":
        value = abs(value) if _finite(value) else None
    elif claim_id == "converged":  # a time, finite when reached: the claim is its existence
        return Finding(claim_id, path, value if _finite(value) else None,
                       "yes" if _finite(value) else "no"
                       if bool(metrics.get("has_truth", True)) and path_exists(metrics, path)
                       else "unknown")
    elif claim_id == "closer_to_true":
        meas = _get(metrics, path.replace("_vs_true_", "_vs_measured_"))
        value = value - meas if _finite(value) and _finite(meas) else None
    return judge(claim_id, value, path)


def path_exists(metrics: dict[str, Any], path: str) -> bool:
    head, _, last = path.rpartition(".")
    node = _get(metrics, head) if head else metrics
    return isinstance(node, dict) and last in node


def windows(metrics: dict[str, Any], section: str) -> list[str]:
    """The analysis windows the run's metrics have for ``section`` (``inertial.x``,
    ``flexible``)."""
    node = _get(metrics, section) or {}
    return [w for w, v in node.items()
            if isinstance(v, dict) and "variation_explained_vs_measured_pct" in v]


def all_findings(metrics: dict[str, Any]) -> list[Finding]:
    """Every claim on every window and parameter the run has."""
    out = [finding(metrics, "grip_squeezed")]
    for section in ("inertial.x", "flexible"):
        out += [finding(metrics, "follows", section=section, window=w)
                for w in windows(metrics, section)]
    for p in ("K", "B", "n"):
        out += [finding(metrics, "near_truth", p=p), finding(metrics, "converged", p=p)]
    for w in windows(metrics, "inertial.x"):
        out += [finding(metrics, "mass_near_truth", window=w),
                finding(metrics, "closer_to_true", window=w)]
    for w in (metrics.get("felt", {}).get("finger") or {}):
        out.append(finding(metrics, "felt_follows", window=w))
    out.append(finding(metrics, "felt_nothing"))
    return out


THESIS_PAIR = {"flexible": "thesis", "inertial": "thesis"}


def thesis_set(metrics: dict[str, Any]) -> tuple[str, dict[str, Any]] | None:
    """Where the thesis's estimators ran in this run: ``("front", metrics)``, ``("beside",
    metrics["beside"])``, or None."""
    if metrics.get("estimators") == THESIS_PAIR:
        return "front", metrics
    b = metrics.get("beside")
    if isinstance(b, dict) and b.get("estimators") == THESIS_PAIR:
        return "beside", b
    return None


def is_thesis_experiment(sc: Scenario, metrics: dict[str, Any]) -> bool:
    """Whether the thesis's published figures apply to this run: a simulation on mmtele's own
    plant with the truth, the thesis's fast and slow bands, the thesis's estimators in front or
    beside, no replay and no live run."""
    bands = {"fast", "slow"}
    return (robot_kind(sc).truth == "exact" and bool(metrics.get("has_truth", True))
            and thesis_set(metrics) is not None
            and "replay" not in metrics and "live" not in metrics
            and bands <= set(sc.windows("inertial")) and bands <= set(sc.windows("flexible")))


def declared_noise(sc: Scenario, kind: str) -> float:
    """The noise [N] an estimator declares (its ``noise`` key, else the sensor's white noise)."""
    if kind == "flexible":
        cfg = sc.estimation.flexible
        return cfg.noise if cfg.noise is not None else sc.sensors.finger_force.noise
    cfg_i = sc.estimation.inertial
    return cfg_i.noise if cfg_i.noise is not None else sc.sensors.wrist_wrench.noise[0]


def reference_name(metrics: dict[str, Any]) -> str:
    """What a final estimate is judged against: the truth, or for an object without
    Hunt-Crossley parameters the batch reference fitted over the run's last window
    (:func:`mmtele.analysis.reference_fit.fit_reference_track`)."""
    r = metrics.get("reference")
    if not r:
        return "the truth"
    track = r.get("track") or []
    if not track:
        return "the batch reference"
    a, b = track[-1]["window"]
    return f"the batch reference of the last {b - a:.0f} s"


def _warn(code: str, message: str, metric: str, figure: Any) -> dict[str, Any]:
    return {"code": code, "message": message, "metric": metric,
            "figure": figure if _finite(figure) or isinstance(figure, dict | list) else None}


CLAMPED_SHARE = 0.01
"""The share of the run with the finger force at the device's limit past which the run warns."""

TARGET_PCT = {"K": 5.0, "B": 20.0, "n": 5.0}
"""How far [%] a final estimate may lie from its truth or reference before the run warns."""


def _estimate_warnings(sc: Scenario, metrics: dict[str, Any]) -> list[dict[str, Any]]:
    out: list[dict[str, Any]] = []
    flex = metrics.get("flexible", {})
    ref = reference_name(metrics)
    frac = flex.get("identifiable_fraction") or {}
    for p, limit in TARGET_PCT.items():
        e = flex.get(f"{p}_final_error_pct")
        if _finite(e) and abs(e) > limit:
            flagged = (f"; it was reported identifiable {100 * frac[p]:.0f} % of the run"
                       if p in frac else "")
            out.append(_warn("far_from_truth", f"final {p} = {flex[f'{p}_final']:.4g} lies "
                             f"{e:+.1f} % from {ref} ({metrics['truth_final'][p]:.4g}), past "
                             f"{limit:g} %{flagged}", f"flexible.{p}_final_error_pct", e))
        f = finding(metrics, "converged", p=p)
        if f.no and p != "B":
            out.append(_warn("not_converged", f"{p} never stayed within "
                             f"{100 * sc.analysis.convergence_band:g} % of {ref} to the end of "
                             "the run", f"flexible.{p}_convergence_s", None))
    share = flex.get("n_at_bound_fraction")
    rng = flex.get("n_range")
    if _finite(share) and share > BY_ID["at_bound"].no and rng:
        out.append(_warn("at_bound", f"n sat at a bound of its range {rng} for "
                         f"{100 * share:.1f} % of the run (final n = {flex.get('n_final'):.4g}): "
                         "the bound, not the data, decided it", "flexible.n_at_bound_fraction",
                         share))
    return out


def _noise_warnings(sc: Scenario, metrics: dict[str, Any]) -> list[dict[str, Any]]:
    out: list[dict[str, Any]] = []
    for kind, section, robust in (
            ("flexible", "flexible", sc.estimation.flexible.method != "thesis"),
            ("inertial", "inertial.x", sc.estimation.inertial.method != "thesis")):
        if not robust:
            continue  # the thesis's RLS declares no noise and has no change detector
        counters = metrics.get("counters", {})
        estimated = counters.get(f"{kind}_noise_estimated_N")
        sigma = estimated if _finite(estimated) else declared_noise(sc, kind)
        if not sigma > 0.0:
            continue
        which = ("estimated from the data at the end of the run" if _finite(estimated)
                 else "declares")
        for w in windows(metrics, section):
            r = _get(metrics, f"{section}.{w}.residual_rms_N")
            f = judge("noise_below_residual", r / sigma if _finite(r) else None,
                      f"{section}.{w}.residual_rms_N")
            if f.yes:
                out.append(_warn("noise_below_residual", f"the {kind} model's residual in the "
                                 f"{w} window ({r:.3g} N RMS) is {r / sigma:.0f} times the noise "
                                 f"its estimator {which} ({sigma:.3g} N): its change detector "
                                 "and its standard deviations assume the smaller", f.metric, r))
                break
        storms = counters.get(f"{kind}_reset_storms")
        if isinstance(storms, int) and storms > 0:
            resets = counters.get(f"{kind}_resets")
            out.append(_warn("reset_storm", f"the {kind} estimator's change detector disarmed "
                             f"{storms} times in a storm of resets ({resets} resets in all): "
                             "errors that large, that often, are the model's misfit, not "
                             "changes of the object, and the detector waits for a fit",
                             f"counters.{kind}_reset_storms", storms))
    return out


def _operator_warnings(metrics: dict[str, Any]) -> list[dict[str, Any]]:
    out: list[dict[str, Any]] = []
    c = metrics.get("counters", {})
    refused = c.get("params_refused")
    delivered = (c.get("link_backward") or {}).get("delivered")
    if isinstance(refused, dict) and refused and delivered:
        n = sum(refused.values())
        share = n / delivered
        if share > BY_ID["params_refused"].yes:
            why = ", ".join(f"{r}: {v}" for r, v in sorted(refused.items(), key=lambda x: -x[1]))
            out.append(_warn("params_refused", f"the operator side refused {n} of {delivered} "
                             f"parameter packets ({100 * share:.1f} %; {why})",
                             "counters.params_refused", refused))
    held = (c.get("safety") or {}).get("grip_held_ticks")
    if isinstance(held, int) and held > 0:
        raised = c["safety"].get("grip_raised_max_mm", math.nan)
        out.append(_warn("grip_held", f"the robot side held the grip open for {held} ticks "
                         f"(up to {raised:.1f} mm wider than commanded) while the operator side's "
                         "force was faded: it closes no further than it held on a healthy link "
                         "(safety.grip_on_fade)", "counters.safety.grip_held_ticks", held))
    c_raw: Any = (metrics.get("rendered") or {}).get("finger_clamped_fraction")
    clamped = float(c_raw) if _finite(c_raw) else 0.0
    if clamped > CLAMPED_SHARE and (metrics.get("felt") or {}).get("operator_side_recorded",
                                                                    True):
        out.append(_warn("finger_clamped", f"the finger force the local model asked for was above "
                         f"the device's limit for {100 * clamped:.1f} % of the run: the operator "
                         "felt the limit there, not the object (operator_side.grip_force_limit, "
                         "operator_side.grip_force_scale)", "rendered.finger_clamped_fraction",
                         clamped))
    felt = metrics.get("felt", {})
    z = felt.get("finger_zero_fraction")
    if _finite(z) and z > BY_ID["felt_nothing"].yes:
        out.append(_warn("felt_nothing", f"the operator felt no finger force for "
                         f"{100 * z:.1f} % of the ticks the robot held the object (stale "
                         f"parameters {100 * felt.get('stale_fraction', 0.0):.1f} % of the run, "
                         f"faded {100 * felt.get('faded_fraction', 0.0):.1f} %)",
                         "felt.finger_zero_fraction", z))
    return out


MEMORY_TAUS = 3.0
"""The relaxing estimator's memory should hold this many of the time constant it found."""


def _memory_warnings(sc: Scenario, metrics: dict[str, Any]) -> list[dict[str, Any]]:
    """A relaxing branch slower than the estimator's memory can tell apart: within a window
    shorter than a few time constants the elastic branch and the branch trade off (a 6 s branch
    under the default 5 s memory gave K 11 % off, flagged; at 20 s, 0.1 %)."""
    relax = metrics.get("relaxation") or {}
    tau = relax.get("tau_final_s")
    lam = sc.estimation.flexible.forgetting
    if not (isinstance(tau, float) and _finite(tau) and lam < 1.0):
        return []
    memory = sc.dt / (1.0 - lam)
    if tau * MEMORY_TAUS <= memory:
        return []
    return [_warn("memory_short", f"the relaxing branch's time constant, {tau:.3g} s, is more "
                  f"than a third of the flexible estimator's memory ({memory:.3g} s): the elastic "
                  f"branch and the relaxing one trade off within it; lengthen it "
                  f"(estimation.flexible.forgetting, {lam:g} now)", "relaxation.tau_final_s",
                  tau)]


def run_warnings(sc: Scenario, metrics: dict[str, Any],
                 marked: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """The warnings of a run (see the module's docstring); ``marked``: what
    :func:`~mmtele.analysis.meaningful.guard` marked."""
    out = _estimate_warnings(sc, metrics) + _noise_warnings(sc, metrics)
    out += _operator_warnings(metrics) + _memory_warnings(sc, metrics)
    clipped = {k: v for k, v in (metrics.get("counters", {}).get("sensor_saturated") or
                                 {}).items() if v}
    if clipped:
        out.append(_warn("sensor_clipped", f"sensor samples clipped at their range: {clipped}",
                         "counters.sensor_saturated", clipped))
    if marked:
        out.append(_warn("not_meaningful", f"{len(marked)} figures are not meaningful and are "
                         "shown as such, each with its reason in its section's "
                         "not_meaningful entry: " + ", ".join(m["metric"] for m in marked),
                         "not_meaningful", [m["metric"] for m in marked]))
    return out


def conclude(sc: Scenario, metrics: dict[str, Any]) -> dict[str, Any]:
    """The last step of a run's metrics, after everything it knows is in them: mark what is not
    meaningful, keep the thesis's figures only where the run is the thesis's experiment, and add
    ``claims`` (every finding) and ``warnings``. Returns ``metrics``, changed in place."""
    marked = guard(metrics)
    if is_thesis_experiment(sc, metrics):
        metrics["thesis"] = THESIS
        metrics["thesis_set"] = thesis_set(metrics)[0]  # type: ignore[index]
    else:
        metrics.pop("thesis", None)
        metrics.pop("thesis_set", None)
    metrics["claims"] = [f.as_dict() for f in all_findings(metrics)]
    metrics["warnings"] = run_warnings(sc, metrics, marked)
    return metrics


__all__ = ["BY_ID", "CLAIMS", "Claim", "Finding", "all_findings", "conclude", "declared_noise",
           "finding", "is_thesis_experiment", "judge", "run_warnings", "thesis_set", "windows"]
