"""The report's comparison of the estimators beside (:mod:`mmtele.replay.beside`) with the
run's own: one figure, ``beside.png``, and one table, on the same samples.

Both sets read the same sensor samples, so their figures differ by the estimator alone. The
table compares them against references they share: the simulator's truth, and the raw
measurement. The filtered force each one fits differs: the robust methods filter force and width
through the same two stages and take the object's shift out of the finger force
(``shift_compensation``), the thesis's take one stage and leave it in.
"""

from __future__ import annotations

import html
from pathlib import Path
from typing import Any

import matplotlib.pyplot as plt
import numpy as np

from mmtele.analysis.console import beside_rows, figure
from mmtele.analysis.plotting import C_EST, C_TRUE, DPI, finish_grid, overview, trace, zoom
from mmtele.analysis.source import RecordSource
from mmtele.scenario import Scenario

C_BESIDE = "#2ca02c"
FIGURE = "beside.png"


def beside_figure(path: Path, src: RecordSource, bsrc: RecordSource, sc: Scenario) -> None:
    """Mass, ``K`` and ``n`` of both sets over the run, and the wrist force of both in the
    slowest band's view, with the truth."""
    second = sc.beside()
    assert second is not None
    first_name = f"{sc.estimation.flexible.method} / {sc.estimation.inertial.method}"
    second_name = f"{second.estimation.flexible.method} / {second.estimation.inertial.method}"
    names = ("m_x_hat", "K_hat", "n_hat", "K_true")
    a, b = overview(src, names), overview(bsrc, names[:3])
    truth = bool(np.isfinite(a("K_true")).any())
    fig, axes = plt.subplots(2, 2, figsize=(11, 6.5), dpi=DPI)
    obj = sc.object
    panels = [(axes[0, 0], "m_x_hat", "m (x) [kg]", "linear", obj.mass,
               (sc.estimation.inertial.m0, second.estimation.inertial.m0)),
              (axes[1, 0], "K_hat", "K [N/m^n]", "log", obj.contact.K,
               (sc.estimation.flexible.K0, second.estimation.flexible.K0)),
              (axes[1, 1], "n_hat", "n [-]", "linear", obj.contact.n,
               (sc.estimation.flexible.n0, second.estimation.flexible.n0))]
    for ax, name, label, scale, true_value, guesses in panels:
        if truth:
            ax.axhline(true_value, color="0.55", ls="--", lw=0.8, label="truth", zorder=1)
        for rec, color, who, guess in ((a, C_EST, first_name, guesses[0]),
                                       (b, C_BESIDE, second_name, guesses[1])):
            v = rec(name)
            if scale == "log":
                v = np.where(v > 0, v, np.nan)
            trace(ax, rec("t"), v, rec.binned, lw=0.9, color=color, label=who, zorder=2)
            ax.plot([rec("t")[0]], [guess], marker="o", ms=5, mfc="none", color=color,
                    ls="none", zorder=5)
        if scale == "log":
            ax.set_yscale("log")
        ax.set_ylabel(label)
        ax.set_title(f"{label.split()[0]}: both sets (circles: initial guesses)", fontsize=9)
        ax.legend(fontsize=7)
    if obj.contact.model == "hunt_crossley":
        axes[1, 1].set_ylim(-3.0, 5.0)
    axes[0, 0].set_ylim(-0.5 * obj.mass, 2.5 * obj.mass)
    ax = axes[0, 1]
    views = sc.views("inertial")
    window = "slow" if "slow" in views else list(views)[-1]
    # the wrist force's filter is the same for both sets: one measured curve
    cols = ("f_wrist_x_filt", "f_wrist_x_hat", "f_wrist_x_true")
    za, zb = zoom(src, views[window], cols), zoom(bsrc, views[window], cols[1:2])
    ax.plot(za("t"), za(cols[0]), color="#9ecae1", lw=0.8, label="measured (filtered)")
    if truth:
        ax.plot(za("t"), za(cols[2]), color=C_TRUE, lw=0.8, ls="--", label="true", zorder=4)
    ax.plot(za("t"), za(cols[1]), color=C_EST, lw=0.9, label=first_name)
    ax.plot(zb("t"), zb(cols[1]), color=C_BESIDE, lw=0.9, label=second_name)
    top = np.nanmax(np.abs(np.concatenate([za(cols[1]), zb(cols[1]), za(cols[2])])))
    if np.isfinite(top) and top > 0:
        ax.set_ylim(-1.6 * top, 1.6 * top)  # the estimates' scale
    ax.set_ylabel("F_x [N]")
    ax.set_title(f"wrist force along x, {window} band's view", fontsize=9)
    ax.legend(fontsize=7, ncol=2, loc="upper right")
    finish_grid(fig, axes, path)


def beside_section(sc: Scenario, metrics: dict[str, Any]) -> str:
    """The report's section: the table of both sets and what it shows, in numbers."""
    second = sc.beside()
    assert second is not None and "beside" in metrics
    fe, ie = sc.estimation, second.estimation
    truth = bool(metrics.get("has_truth", True))
    rows = "\n".join(
        f"<tr><td>{html.escape(q)}</td><td>{figure(a, d, u)}</td><td>{figure(b, d, u)}</td>"
        + (f"<td>{figure(t, d, u)}</td>" if truth else "") + "</tr>"
        for q, a, b, t, d, u in beside_rows(metrics))
    ref = ("the simulator's truth and the raw measurement, which both share" if truth
           else "the raw measurement, which both share (the recording has no truth)")
    def who(e: Any) -> str:
        return "the thesis's" if (e.flexible.method, e.inertial.method) == ("thesis", "thesis") \
            else "mmtele's"

    prior = (f"from the thesis's own guess (mass {ie.inertial.m0:g} kg)"
             if ie.inertial.method == "thesis" else
             f"from its prior (mass {ie.inertial.m0:g} kg), not from the answer")
    felt = metrics.get("felt") or {}
    sent = (": the operator side rendered from the first set"
            if felt.get("operator_side_recorded", True) else "")
    head = who(ie)
    head = f"{head[0].upper() + head[1:]} estimators beside {who(fe)}"
    return f"""<h2>{head}, on the same samples</h2>
<p>The robot side ran a second set of estimators over the same sensor samples as the first
(<code>estimation.beside</code>): flexible <code>{html.escape(ie.flexible.method)}</code> and
inertial <code>{html.escape(ie.inertial.method)}</code> beside
<code>{html.escape(fe.flexible.method)}</code> and <code>{html.escape(fe.inertial.method)}</code>.
Its parameters were recorded, not sent{sent}.
The second set starts {prior}. Both are judged against {ref}: the filtered force each fits
differs, as the robust methods take the object's shift out of the finger force.</p>
<table><tr><th>quantity</th><th>{html.escape(fe.flexible.method)} /
{html.escape(fe.inertial.method)}</th><th>{html.escape(ie.flexible.method)} /
{html.escape(ie.inertial.method)}</th>{"<th>truth</th>" if truth else ""}</tr>
{rows}
</table>
{_beside_finding(metrics)}"""


def _beside_finding(metrics: dict[str, Any]) -> str:
    """What the table shows of the finger force, from each set's own findings: which sets
    follow its variation in which window, and, for a held grip seen in the data, why."""
    from mmtele.analysis import prose
    from mmtele.analysis.claims import finding, windows

    verdict, grip = prose.grip(metrics)
    sets = (("the first set", metrics), ("the set beside", metrics["beside"]))
    said = []
    for name, m in sets:
        for w in windows(m, "flexible"):
            f = finding(m, "follows", section="flexible", window=w)
            if f.value is None:
                continue
            how = "follows" if f.yes else "does not follow" if f.no else "follows in part"
            said.append(f"{name} {how} the finger force's variation in the {w} window "
                        f"({f.value:.1f} % vs measured)")
    if not said:
        return ""
    first = "; ".join(said)
    text = html.escape((grip + " " if grip else "") + first[0].upper() + first[1:] + ".")
    if verdict == "held" and all(finding(m, "follows", section="flexible", window=w).no
                                 for _, m in sets for w in windows(m, "flexible")):
        text += (" With a constant penetration the variation comes from the object's shift, "
                 "which a contact model cannot produce; what separates the sets there is "
                 f"whether their parameters are physical and say what the data determine "
                 f"(<i>{FIGURE}</i>).")
    return f"<p>{text}</p>"


__all__ = ["FIGURE", "beside_figure", "beside_section"]
