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
from mmtele.studies.delay_attribution import (  # noqa: E402
    NAMES,
    OBJECTS,
    grip_sentences,
    part_rtts,
    sentences,
)

COLORS = {"mmt": "tab:blue", "dfr": "tab:red", "wave": "tab:green", "tdpa": "tab:orange"}


def _x(rtt: list[int]) -> list[float]:
    return [max(float(r), 3.0) for r in rtt]  # 0 ms drawn at 3 ms on the log axis


def _metric_figure(path: Path, results: dict[str, Any], key: str, ylabel: str,
                   log_y: bool = True) -> None:
    sweep = results["sweep"]
    n = len(sweep)
    cols = min(n, 3)
    rows_n = (n + cols - 1) // cols
    fig, axes = plt.subplots(rows_n, cols, figsize=(4.6 * cols, 3.8 * rows_n), sharey=True,
                             squeeze=False)
    flat = list(axes.flat)
    for ax, (cond, archs) in zip(flat, sweep.items(), strict=False):
        for arch, rows in archs.items():
            rtt = [int(float(r)) for r in part_rtts({arch: rows})]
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
        ax.set_title(cond, fontsize=10)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
    for ax in flat[n:]:
        ax.set_visible(False)
    for r in range(rows_n):
        axes[r][0].set_ylabel(ylabel, fontsize=9)
    fig.suptitle(f"{ylabel} against delay (x: unstable run)")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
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
            for r in (float(k) for k in part_rtts({arch: rows})):
                row = rows[f"{r:g}"]
                if not row["stable"] and first is None:
                    first = r
                elif row["stable"] and first is not None and r > first \
                        and math.isfinite(key_value(row, "grip_error_pct")):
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


_ROWS = (("grip_error_pct", "grip error % (true object)"),
         ("hand_error_pct", "hand error % (true object)"),
         ("grip_error_meas_pct", "grip error % (measured)"),
         ("hand_error_meas_pct", "hand error % (measured)"),
         ("po.hand.max_J", "PO hand max J"),
         ("po.grip.max_J", "PO grip max J"),
         ("second_half.grip_error_pct", "grip error %, 2nd half (true object)"),
         ("second_half.grip_error_meas_pct", "grip error %, 2nd half (measured)"),
         ("faded_fraction", "share of the window faded"),
         ("max_step_grip_N", "grip step N"),
         ("max_step_hand_N", "hand step N"),
         ("update_energy_J", "update energy J"),
         ("pc_dissipated_J", "PC dissipated J"),
         ("object_force_max_N", "object: largest finger force N"),
         ("object_penetration_max_mm", "object: deepest penetration mm"),
         ("slip_fraction", "object: share of the run slipping"),
         ("object_gripped_fraction", "object: share of the window in the grip"),
         ("safety.limited_ticks", "robot: ticks limited"))
"""The rows of each part's table: metric key and label (a row with no finite value is left
out: a MuJoCo object has no true parameters, so no error against them)."""

FIGS = (
    ("stability_hand.png", "po.hand.max_J", "hand port: largest PO energy [J]"),
    ("stability_grip.png", "po.grip.max_J", "grip port: largest PO energy [J]"),
    ("transparency_grip.png", "grip_error_pct", "grip force error, true object [% of RMS]"),
    ("transparency_hand.png", "hand_error_pct", "hand force error, true object [% of RMS]"),
    ("measured_grip.png", "grip_error_meas_pct", "grip force error, measured [% of RMS]"),
    ("measured_hand.png", "hand_error_meas_pct", "hand force error, measured [% of RMS]"),
    ("object_force.png", "object_force_max_N", "largest finger force on the object [N]"),
    ("force_jump.png", "max_step_grip_N", "largest grip force step [N per tick]"),
    ("force_jump_hand.png", "max_step_hand_N", "largest hand force step [N per tick]"),
)


def _unstable_table(results: dict[str, Any]) -> list[str]:
    archs = list(NAMES)
    parts = ["<h2>Where each architecture goes unstable</h2><table><tr><th>part</th>"
             + "".join(f"<th>{NAMES[a]}</th>" for a in archs) + "</tr>"]
    for cond, by_arch in results["first_unstable_rtt_ms"].items():
        cells = []
        for a in archs:
            if a not in by_arch:
                cells.append("<td>not run</td>")
                continue
            v = by_arch[a]
            cells.append(f"<td>{'stable throughout' if v is None else f'{v:g} ms round trip'}"
                         "</td>")
        parts.append(f"<tr><td>{html.escape(cond)}</td>{''.join(cells)}</tr>")
    parts.append("</table>")
    return parts


def _split_table(results: dict[str, Any]) -> list[str]:
    """Each architecture's error against the measured force at zero delay and what the delay
    adds to it, per part and port (:func:`~mmtele.studies.delay_attribution.split`)."""
    from mmtele.studies.delay_attribution import attribution

    att = results.get("attribution") or attribution(results)
    rows = ["<table><tr><th>part</th><th>architecture</th><th>port</th>"
            "<th>at zero delay %</th><th>largest with delay %</th><th>at [ms]</th>"
            "<th>the delay adds [points]</th></tr>"]
    for cond, archs in att["by_part"].items():
        for arch, ports in archs.items():
            for port, sp in ports.items():
                if sp is None:
                    continue
                rows.append(f"<tr><td>{html.escape(cond)}</td><td>{NAMES[arch]}</td>"
                            f"<td>{port}</td><td>{_f(sp['at_zero_pct'], 1)}</td>"
                            f"<td>{_f(sp['worst_pct'], 1)}</td><td>{sp['worst_rtt_ms']:g}</td>"
                            f"<td>{_f(sp['delay_adds_points'], 1)}</td></tr>")
    rows.append("</table>")
    return rows


def _part_table(cond: str, archs: dict[str, dict[str, Any]]) -> list[str]:
    rtt = part_rtts(archs)
    engines = sorted({row["engine"] for rows in archs.values() for row in rows.values()
                      if row.get("engine")})
    on = f" ({', '.join(engines)})" if engines else ""
    parts = [f"<h2>{html.escape(cond)}: {html.escape(OBJECTS.get(cond, ''))}{on}</h2>"
             "<table><tr><th>architecture</th><th>metric</th>"
             + "".join(f"<th>{r} ms</th>" for r in rtt) + "</tr>"]
    for arch, rows in archs.items():
        for key, label in _ROWS:
            vals = [key_value(rows[r], key) if r in rows else math.nan for r in rtt]
            if all(not math.isfinite(v) for v in vals):
                continue
            cells = "".join(f"<td class='{_mark(rows[r], key, v) if r in rows else ''}'>"
                            f"{_f(v, 3)}</td>" for r, v in zip(rtt, vals, strict=True))
            parts.append(f"<tr><td>{NAMES[arch]}</td><td>{label}</td>{cells}</tr>")
    parts.append("</table>")
    return parts


def _md_cell(row: dict[str, Any] | None, grip: str, hand: str) -> str:
    if row is None:
        return ""

    def f(v: float) -> str:
        return "-" if not math.isfinite(v) else (f"{v:.1f}" if v < 100.0 else f"{v:.0f}")

    g, h = key_value(row, grip), key_value(row, hand)
    reflex = (row.get("safety") or {}).get("reflex", "none") != "none"
    return f"{f(g)} / {f(h)}{'' if row['stable'] else ' *'}{' r' if reflex else ''}"


def markdown_tables(results: dict[str, Any]) -> str:
    """The study's headline tables as Markdown (``tables.md``, quoted in
    ``docs/teleoperation.md`` and checked against a fresh study by ``make test-long``): per
    part, grip / hand error [%] against the true object at the device's state and against the
    robot's measured force, per round trip; ``*`` where the run is unstable, ``r`` where a
    robot-side reflex tripped (the robot then stops, so an error against what it measures
    says little), ``-`` where a figure is not meaningful or has no truth."""
    out = []
    for cond, archs in results["sweep"].items():
        rtt = part_rtts(archs)
        out.append(f"**{cond}** ({OBJECTS.get(cond, cond)}), grip / hand error [%]:")
        out.append("")
        out.append("| architecture, against | " + " | ".join(f"{r} ms" for r in rtt) + " |")
        out.append("| --- |" + " --- |" * len(rtt))
        for arch, rows in archs.items():
            for grip, hand, against in (("grip_error_pct", "hand_error_pct", "true object"),
                                        ("grip_error_meas_pct", "hand_error_meas_pct",
                                         "measured")):
                out.append(f"| {NAMES[arch]}, {against} | " + " | ".join(
                    _md_cell(rows.get(r), grip, hand) for r in rtt) + " |")
        out.append("")
    return "\n".join(out)


def write_delay_report(out_dir: Path, results: dict[str, Any]) -> Path:
    """``report.html``, ``tables.md`` and the figures of the delay study."""
    (out_dir / "tables.md").write_text(markdown_tables(results), encoding="utf-8")
    for name, key, label in FIGS:
        _metric_figure(out_dir / name, results, key, label)
    parts = ["<!doctype html><html lang='en'><head><meta charset='utf-8'>"
             f"<title>mmtele study: delay</title><style>{CSS}</style></head><body>",
             "<h1>mmtele study: delay</h1>",
             f"<p>Scenario <code>teleop</code> in every part; transparency from "
             f"{results['transparency_from_s']:g} s on, against the true object at the device's "
             "state where the engine has one, and against the force the robot measured at the "
             "same tick on both engines; a run is stable when neither port's passivity "
             f"observer gives the operator more than {results['energy_bound_J']:g} J. "
             "Every architecture runs with the same robot-side safety: the reference limiter, "
             "the force reflexes, the stop when the operator is lost and the grip rule. The "
             "operator side's slew limit is MMT's alone (TDPA's passivity controller must have "
             f"the last word on the force). {took(results)}</p>"]
    parts += _unstable_table(results)
    parts.append(f"<p class='note'>Cells: <span class='bad'>bad</span> where the run is "
                 "unstable; <span class='good'>good</span> where it is stable and the force "
                 f"error is under {GOOD_ERROR_PCT:g} % of the force's RMS.</p>")
    reasons = _stable_again(results)
    if reasons:
        parts.append("<p>Stable again at a longer delay: " + "; ".join(reasons) + ".</p>")
    parts.append("<h2>What comes from the model and what from the delay</h2><p>Each "
                 "error against the measured force at zero delay is what the coupling "
                 "and, for MMT, its model class and estimate make without delay; the delay "
                 "adds the rest (the largest it adds over the round trips run). Where the "
                 "same loop ran with only MMT's class changed, the difference is the "
                 "class's.</p>")
    parts += _split_table(results)
    said = sentences(results, OBJECTS, splits=False)
    if said:
        parts.append("<ul>" + "".join(f"<li>{html.escape(x)}</li>" for x in said) + "</ul>")
    grip = grip_sentences(results, OBJECTS)
    if grip:
        parts.append("<h2>What the operator felt, and what the grip did to the object</h2><ul>"
                     + "".join(f"<li>{html.escape(x)}</li>" for x in grip) + "</ul>")
    for cond, archs in results["sweep"].items():
        parts += _part_table(cond, archs)
    for name, _key, label in FIGS:
        parts.append(f"<h3>{html.escape(label)}</h3><img src='{name}' width='1100'>")
    parts.append("</body></html>")
    path = out_dir / "report.html"
    path.write_text("\n".join(parts), encoding="utf-8")
    return path
