"""The summary a run prints: the share of each force's variation its estimate follows (the
headline), the thesis's own measure beside it, and the final estimates beside the truth, with
units. Every sentence under the table comes from a finding of the run
(:mod:`mmtele.analysis.prose`); the thesis's figures appear only where the run is the thesis's
experiment, and the run's warnings come first."""

from __future__ import annotations

import math
import textwrap
from typing import Any

UNITS = {"m_kg": "kg", "K": "N/m^n", "B": "N s/m^(n+1)", "n": "-"}


def _pct(v: Any, width: int = 10) -> str:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return f"{'-':>{width}s}"
    return f"{v:{width - 2}.1f} %"


def _num(v: Any) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return f"{'-':>12s}"
    return f"{v:12.4g}"


def _dash_or(v: Any, digits: int, unit: str) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "-"
    return f"{v:.{digits}f}{unit}"


def beside_rows(metrics: dict[str, Any]) -> list[tuple[str, Any, Any, Any, int, str]]:
    """(quantity, first set, second set, truth, digits, unit) for the table and the console."""
    first, second = metrics, metrics["beside"]
    truth = bool(metrics.get("has_truth", True))
    ref = "true" if truth else "raw"
    rows: list[tuple[str, Any, Any, Any, int, str]] = []
    for kind, get in (("inertial (x)", lambda m: m["inertial"]["x"]),
                      ("flexible", lambda m: m["flexible"])):
        for w, res in get(first).items():
            if not (isinstance(res, dict) and "variation_explained_vs_raw_pct" in res):
                continue
            other = get(second).get(w, {})
            rows.append((f"{kind}, {w}: variation followed vs {ref}",
                         res.get(f"variation_explained_vs_{ref}_pct"),
                         other.get(f"variation_explained_vs_{ref}_pct"), None, 1, " %"))
            if kind.startswith("inertial") and truth:
                rows.append((f"{kind}, {w}: mass error, mean |e|",
                             res["mass_error_pct"]["mean_abs"],
                             other.get("mass_error_pct", {}).get("mean_abs"), None, 1, " %"))
    ix, bx = first["inertial"]["x"], second["inertial"]["x"]
    if truth:
        rows.append(("mass convergence (x, +-5 %)", ix["mass_convergence_s"],
                     bx["mass_convergence_s"], None, 2, " s"))
    tf = metrics.get("truth_final", {})
    rows.append(("final m (x) [kg]", ix["mass_final_kg"], bx["mass_final_kg"], tf.get("m_kg"),
                 4, ""))
    for p, unit in (("K", "N/m^n"), ("B", "N s/m^(n+1)"), ("n", "-")):
        rows.append((f"final {p} [{unit}]", first["flexible"][f"{p}_final"],
                     second["flexible"][f"{p}_final"], tf.get(p), 4, ""))
    frac = second["flexible"].get("identifiable_fraction")
    if frac:
        for p in ("K", "n"):
            rows.append((f"{p} reported identifiable (share of ticks)", None,
                         100.0 * frac[p], None, 0, " %"))
    return rows


def figure(v: Any, digits: int, unit: str) -> str:
    """A table figure: significant digits for the parameters, fixed for percentages."""
    if unit or v is None or not isinstance(v, float | int) or not math.isfinite(v):
        return _dash_or(v, digits, unit)
    return f"{v:.{digits}g}"


def beside_lines(metrics: dict[str, Any]) -> list[str]:
    """The console's block of both sets."""
    b = metrics["beside"]["estimators"]
    a = metrics["estimators"]
    head = f"{a['flexible']}/{a['inertial']}"
    other = f"{b['flexible']}/{b['inertial']}"
    truth = bool(metrics.get("has_truth", True))
    lines = [f"{'beside, on the same samples':46s}{head:>14s}{other:>25s}"
             + (f"{'truth':>10s}" if truth else "")]
    for q, x, y, t, d, u in beside_rows(metrics):
        t = t if truth else None
        lines.append(f"{'  ' + q:46s}{figure(x, d, u):>14s}{figure(y, d, u):>25s}"
                     f"{figure(t, d, u) if t is not None else '':>10s}".rstrip())
    return lines


def thesis_rows(metrics: dict[str, Any]) -> list[tuple[str, Any, Any, Any, str]]:
    """(figure, the thesis's, its estimators' here vs measured, vs true, unit): the thesis's
    figures of merit for the set of the run that holds its estimators (front or beside)."""
    from mmtele.analysis.claims import thesis_set

    where = thesis_set(metrics)
    if where is None or "thesis" not in metrics:
        return []
    ts, th = where[1], metrics["thesis"]
    h = ts["headline"]
    rows = []
    for kind, sec in (("inertial", ts["inertial"]["x"]), ("flexible", ts["flexible"])):
        for w in ("fast", "slow"):
            rows.append((f"{kind}{' (x)' if kind == 'inertial' else ''}, {w} band",
                         th[f"{kind}_error_{w}_pct"], h[f"{kind}_error_{w}_pct"],
                         sec.get(w, {}).get("mean_error_vs_true_pct"), " %"))
    rows.append(("mass convergence (x, +-5 %)", th["mass_convergence_s"],
                 h["mass_convergence_s"], None, " s"))
    return rows


def thesis_lines(metrics: dict[str, Any]) -> list[str]:
    """The console's block of the thesis's figures, for its estimators run beside."""
    lines = [f"{'the thesis by its measure, mean|e| / RMS F':46s}{'thesis':>10s}"
             f"{'its estimators here':>21s}{'vs true':>10s}"]
    for q, a, b, t, u in thesis_rows(metrics):
        lines.append(f"{'  ' + q:46s}{_dash_or(a, 2, u):>10s}{_dash_or(b, 2, u):>21s}"
                     f"{_dash_or(t, 2, u) if t is not None else '':>10s}".rstrip())
    return lines


def summary_table(metrics: dict[str, Any]) -> str:
    """The table ``mmtele run``, ``replay`` and ``report`` print."""
    from mmtele.analysis import prose

    h = metrics["headline"]
    # the thesis's published figures beside this table only where its estimators are in front;
    # run beside, they have their own block (thesis_lines)
    th = (metrics.get("thesis") or {}) if metrics.get("thesis_set") == "front" else {}
    inert, flex = metrics["inertial"]["x"], metrics["flexible"]

    def of(section: dict[str, Any], w: str, key: str) -> Any:
        return section.get(w, {}).get(key)

    lines = [
        f"{'':30s}{'variation followed':>22s}{'thesis measure: mean|e| / RMS F':>40s}",
        f"{'estimate, window':30s}{'vs measured':>12s}{'vs true':>10s}"
        f"{'thesis':>12s}{'vs measured':>14s}{'vs true':>12s}",
    ]
    for kind, sec in (("inertial (x)", inert), ("flexible", flex)):
        short = kind.split()[0]
        for w in [w for w in sec if isinstance(sec[w], dict) and "mean_error_vs_measured_pct"
                  in sec[w]]:  # the windows the run had: fast and slow, or all
            key = f"{short}_error_{w}_pct"
            label = f"{kind}, {w}" + (" band" if w in ("fast", "slow") else "")
            lines.append(f"{label:30s}"
                         f"{_pct(of(sec, w, 'variation_explained_vs_measured_pct'), 12)}"
                         f"{_pct(of(sec, w, 'variation_explained_vs_true_pct'))}"
                         f"{_pct(th.get(key), 12)}{_pct(sec[w]['mean_error_vs_measured_pct'], 14)}"
                         f"{_pct(of(sec, w, 'mean_error_vs_true_pct'), 12)}")
    conv = h.get("mass_convergence_s")
    reached = conv is not None and math.isfinite(conv)
    thesis_conv = th.get("mass_convergence_s")
    lines.append(f"{'mass convergence (x, +-5 %)':30s}{'':22s}"
                 + (f"{thesis_conv:10.2f} s" if thesis_conv is not None else f"{'-':>12s}")
                 + (f"{conv:12.2f} s" if reached else f"{'not reached':>14s}"
                    if metrics.get("has_truth", True) else f"{'no truth':>14s}"))
    truth = metrics.get("truth_final", {})
    lines.append(f"{'final estimate':30s}{'estimate':>12s}{'truth':>12s}  unit")
    finals = [("m (x)", inert.get("mass_final_kg"), "m_kg"), ("K", flex.get("K_final"), "K"),
              ("B", flex.get("B_final"), "B"), ("n", flex.get("n_final"), "n")]
    for label, v, key in finals:
        lines.append(f"{'  ' + label:30s}{_num(v)}{_num(truth.get(key))}  {UNITS[key]}")
    if "thesis" not in metrics:
        lines.append("thesis: this run is not the thesis's experiment; its published figures "
                     "do not apply")
    elif metrics.get("thesis_set") == "beside":
        lines += thesis_lines(metrics)
    _, grip = prose.grip(metrics)
    said = [prose.front(metrics), *([grip] if grip else []),
            *prose.mass_convergence(metrics),
            *prose.follows(metrics, "flexible", "finger-force"), *prose.parameters(metrics),
            *prose.felt(metrics)]
    for sentence in said:
        lines += textwrap.wrap(sentence, 96, subsequent_indent="  ")
    lines += textwrap.wrap("variation followed: 1 - var(F - F_est) / var(F) over the window, "
                           "what an operator feels; the thesis's measure divides by RMS F, which "
                           "a constant grip force dominates", 96, subsequent_indent="  ")
    if "beside" in metrics:
        lines += beside_lines(metrics)
    ws = metrics.get("warnings") or []
    if ws:
        lines.append(f"warnings ({len(ws)}), each from a metric in metrics.json (warnings):")
        for w in ws:
            text = (f"{len(w['figure'])} figures are not meaningful (their reasons: "
                    "metrics.json, not_meaningful)" if w["code"] == "not_meaningful"
                    else w["message"])
            lines += textwrap.wrap(f"{w['code']}: {text}", 96, initial_indent="  ! ",
                                   subsequent_indent="    ")
    if "real_time_factor" in metrics:
        lines.append(f"{'simulation speed':30s}{metrics['real_time_factor']:10.0f} x real time")
    return "\n".join(lines)
