"""Figures and report of the delay study: one plot per metric against the round trip."""

from __future__ import annotations

import html
import math
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from mmtele.analysis.style import CSS  # noqa: E402
from mmtele.studies import took  # noqa: E402

COLORS = {"mmt": "tab:blue", "dfr": "tab:red", "wave": "tab:green", "tdpa": "tab:orange"}
NAMES = {"mmt": "MMT", "dfr": "direct force reflection", "wave": "wave variables",
         "tdpa": "TDPA"}


def _x(rtt: list[int]) -> list[float]:
    return [max(float(r), 3.0) for r in rtt]  # 0 ms drawn at 3 ms on the log axis


def _metric_figure(path: Path, results: dict[str, Any], key: str, ylabel: str,
                   log_y: bool = True) -> None:
    rtt = results["rtt_ms"]
    fig, axes = plt.subplots(1, 2, figsize=(11, 4), sharey=True)
    for ax, (cond, archs) in zip(axes, results["sweep"].items(), strict=True):
        for arch, rows in archs.items():
            ys = [key_value(rows[str(r)], key) for r in rtt]
            ax.plot(_x(rtt), ys, "-o", color=COLORS[arch], label=NAMES[arch], ms=4)
            bad = [(x, y) for x, y, r in zip(_x(rtt), ys, rtt, strict=True)
                   if not rows[str(r)]["stable"]]
            if bad:
                ax.plot(*zip(*bad, strict=True), "x", color=COLORS[arch], ms=10, mew=2)
        ax.set_xscale("log")
        if log_y:
            ax.set_yscale("log")
        ax.set_xlabel("round-trip delay [ms] (0 drawn at 3)")
        ax.set_title(f"{cond}: " + ", ".join(f"{k} {v:g}" for k, v in
                                              results["conditions"][cond].items()))
        ax.grid(True, which="both", alpha=0.3)
    axes[0].set_ylabel(ylabel)
    axes[0].legend(fontsize=8)
    fig.suptitle(f"{ylabel} against delay (x: unstable run)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def key_value(row: dict[str, Any], key: str) -> float:
    """A metric of a run by dotted key, as a float (NaN if missing)."""
    v: Any = row
    for part in key.split("."):
        v = v.get(part) if isinstance(v, dict) else None
    return float(v) if isinstance(v, int | float) else math.nan


def _f(v: Any, digits: int = 2) -> str:
    if not isinstance(v, int | float) or not math.isfinite(v):
        return "-"
    return f"{v:.{digits}f}" if abs(v) < 1e4 else f"{v:.2e}"


GOOD_ERROR_PCT = 20.0
"""A stable run whose force error is under this share of the force's RMS is marked good."""


def _mark(row: dict[str, Any], key: str, v: float) -> str:
    """The cell's class: bad where the run is unstable, good where an error is small."""
    if not row["stable"]:
        return "bad"
    if key.endswith("_error_pct") and math.isfinite(v) and v < GOOD_ERROR_PCT:
        return "good"
    return ""


def _stable_again(results: dict[str, Any]) -> list[str]:
    """Why an architecture unstable at some delay passes the energy bound at a longer one, in
    the run's own numbers: the bound counts the net energy the device gives the operator, and a
    force this far out of step with the motion takes back over a cycle about what it gives. It
    passes the stability bound and fails transparency, which its error columns show."""
    out = []
    bound = results["energy_bound_J"]
    for cond, archs in results["sweep"].items():
        for arch, rows in archs.items():
            first = None
            for r in results["rtt_ms"]:
                row = rows[str(r)]
                if not row["stable"] and first is None:
                    first = r
                elif row["stable"] and first is not None and r > first:
                    po = max(key_value(row, "po.hand.max_J"), key_value(row, "po.grip.max_J"))
                    out.append(
                        f"{NAMES[arch]}, {html.escape(cond)}, {r:g} ms: its observers' largest "
                        f"net energy is {po:.3g} J against the {bound:g} J bound, because its "
                        "force is so far out of step with the motion (grip error "
                        f"{_f(row.get('grip_error_pct'), 0)} %, hand "
                        f"{_f(row.get('hand_error_pct'), 0)} % of the force's RMS) that over a "
                        "cycle it takes back about what it gives: stable by the bound, and not "
                        "transparent")
    return out


def write_delay_report(out_dir: Path, results: dict[str, Any]) -> Path:
    """``report.html`` and the figures of the delay study."""
    figs = [
        ("stability_hand.png", "po.hand.max_J", "hand port: largest PO energy [J]"),
        ("stability_grip.png", "po.grip.max_J", "grip port: largest PO energy [J]"),
        ("transparency_grip.png", "grip_error_pct", "grip force error [% of RMS]"),
        ("transparency_hand.png", "hand_error_pct", "hand force error [% of RMS]"),
        ("force_jump.png", "max_step_grip_N", "largest grip force step [N per tick]"),
        ("force_jump_hand.png", "max_step_hand_N", "largest hand force step [N per tick]"),
    ]
    for name, key, label in figs:
        _metric_figure(out_dir / name, results, key, label)
    rtt = results["rtt_ms"]
    parts = ["<!doctype html><html lang='en'><head><meta charset='utf-8'>"
             f"<title>mmtele study: delay</title><style>{CSS}</style></head><body>",
             "<h1>mmtele study: delay</h1>",
             f"<p>Scenario <code>teleop</code>; transparency from "
             f"{results['transparency_from_s']:g} s on, against the true object at the device's "
             f"state; a run is stable when neither port's passivity observer gives the operator "
             f"more than {results['energy_bound_J']:g} J. {took(results)}</p>"]
    parts.append("<h2>Where each architecture goes unstable</h2><table><tr><th>condition</th>"
                 + "".join(f"<th>{NAMES[a]}</th>" for a in next(iter(
                     results["first_unstable_rtt_ms"].values()))) + "</tr>")
    for cond, archs in results["first_unstable_rtt_ms"].items():
        parts.append(f"<tr><td>{cond}</td>" + "".join(
            f"<td>{'stable throughout' if v is None else f'{v:g} ms round trip'}</td>"
            for v in archs.values()) + "</tr>")
    parts.append("</table>")
    parts.append(f"<p class='note'>Cells: <span class='bad'>bad</span> where the run is "
                 "unstable; <span class='good'>good</span> where it is stable and the force "
                 f"error is under {GOOD_ERROR_PCT:g} % of the force's RMS.</p>")
    reasons = _stable_again(results)
    if reasons:
        parts.append("<p>Stable again at a longer delay: " + "; ".join(reasons) + ".</p>")
    for cond, archs in results["sweep"].items():
        parts.append(f"<h2>{html.escape(cond)}</h2><table><tr><th>architecture</th>"
                     "<th>metric</th>" + "".join(f"<th>{r} ms</th>" for r in rtt) + "</tr>")
        for arch, rows in archs.items():
            for key, label in (("grip_error_pct", "grip error %"),
                               ("hand_error_pct", "hand error %"),
                               ("po.hand.max_J", "PO hand max J"),
                               ("po.grip.max_J", "PO grip max J"),
                               ("max_step_grip_N", "grip step N"),
                               ("max_step_hand_N", "hand step N"),
                               ("update_energy_J", "update energy J"),
                               ("pc_dissipated_J", "PC dissipated J")):
                vals = [key_value(rows[str(r)], key) for r in rtt]
                if all(not math.isfinite(v) for v in vals):
                    continue
                cells = "".join(
                    f"<td class='{_mark(rows[str(r)], key, v)}'>{_f(v, 3)}</td>"
                    for r, v in zip(rtt, vals, strict=True))
                parts.append(f"<tr><td>{NAMES[arch]}</td><td>{label}</td>{cells}</tr>")
        parts.append("</table>")
    for name, _key, label in figs:
        parts.append(f"<h3>{html.escape(label)}</h3><img src='{name}' width='1100'>")
    parts.append("</body></html>")
    path = out_dir / "report.html"
    path.write_text("\n".join(parts), encoding="utf-8")
    return path
