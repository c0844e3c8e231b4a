"""The report's section on the contact model's class: the relaxing branch against its truth, and,
under ``select``, the class chosen over time with each class's out-of-sample evidence (the
metrics of :mod:`mmtele.analysis.model_choice`), and its figure."""

from __future__ import annotations

import html
import math
from pathlib import Path
from typing import Any

import matplotlib.pyplot as plt
import numpy as np

from mmtele.analysis.model_choice import CLASSES, EVIDENCE, meaningful, stretches
from mmtele.analysis.plotting import DPI, save_png
from mmtele.analysis.source import RecordSource

FIGURE = "model_choice.png"
_LABEL = {"hunt_crossley": "Hunt-Crossley", "kelvin_voigt": "Kelvin-Voigt",
          "relaxing": "relaxing (Hunt-Crossley + Maxwell)"}
_COLOR = {"hunt_crossley": "#1f77b4", "kelvin_voigt": "#2ca02c", "relaxing": "#d62728"}


def _pct(v: Any) -> str:
    return f"{100.0 * v:.1f} %" if isinstance(v, float) and math.isfinite(v) else "&ndash;"


def model_section(metrics: dict[str, Any]) -> str:
    """The section's HTML, empty where the run has neither a branch nor a choice."""
    parts = []
    relax = metrics.get("relaxation")
    if relax:
        rows = [("k_r [N/m]", relax["k_true"], relax["k_final"], relax["k_std"],
                 relax.get("k_error_pct"), relax["k_identifiable_share"]),
                ("tau_r [s]", relax["tau_true_s"], relax["tau_final_s"], relax["tau_std_s"],
                 relax.get("tau_error_pct"), relax["tau_identifiable_share"])]
        never = bool(relax.get("never_in_use"))
        body = "".join(
            f"<tr><td>{name}</td><td>{truth:.4g}</td><td>{est:.4g}</td><td>{sd:.3g}</td>"
            f"<td>{'&ndash;' if err is None else f'{err:+.1f} %'}</td>"
            f"<td>{'never in use' if never else _pct(share)}</td>"
            f"</tr>" for name, truth, est, sd, err, share in rows)
        note = ("" if relax["branches_true"] <= 1 else
                f"<p class='note'>The object has {relax['branches_true']} branches; the "
                f"estimator fits one, and is compared with the first.</p>")
        parts.append("<h3>The relaxing branch</h3><table><tr><th>parameter</th><th>truth</th>"
                     "<th>final estimate</th><th>its deviation</th><th>error</th>"
                     f"<th>flagged identifiable, while in use</th></tr>{body}</table>{note}")
    choice = metrics.get("model_choice")
    if choice:
        parts.append(_choice_html(choice))
    if not parts:
        return ""
    return "<h2>The contact model's class</h2>" + "".join(parts)


def _choice_html(choice: dict[str, Any]) -> str:
    shares = choice.get("chosen_share", {})
    ev = choice.get("evidence", {})
    rows = "".join(
        f"<tr><td>{_LABEL[name]}</td><td>{_pct(shares.get(name))}</td>"
        f"<td>{_pct(ev.get(name, {}).get('median'))}</td>"
        f"<td>{_pct(ev.get(name, {}).get('worst'))}</td></tr>" for name in CLASSES.values())
    switches = choice.get("switches", [])
    said = ", ".join(f"to {_LABEL.get(s['to'], s['to'])} at {s['t_s']:.1f} s" for s in switches)
    lines = [f"The robot side chose {_LABEL.get(choice.get('final', ''), 'none')} at the end, "
             f"after {len(switches)} switch{'es' if len(switches) != 1 else ''}"
             f"{': ' + said if said else ''}."]
    if "not_meaningful" in choice:
        lines.append(f"The evidence is not meaningful: {choice['not_meaningful']}.")
    else:
        lines.append(f"Evidence from the {choice['stretches_meaningful']} of "
                     f"{choice['stretches']} one-second stretches whose force varied by at "
                     f"least ten times the sensor's noise.")
    return (f"<h3>The class chosen by evidence</h3><p>{html.escape(' '.join(lines))}</p>"
            "<table><tr><th>class</th>"
            f"<th>in use (contact ticks from {choice.get('judged_from_s', 0.0):.0f} s)</th>"
            "<th>next second predicted, frozen (median)</th><th>worst stretch</th></tr>"
            f"{rows}</table><p class='note'>Predicted: 1 - SSE / SST of each one-second "
            "stretch, with the class's parameters frozen at the stretch's start (out of "
            "sample). A class with more parameters is chosen only where it predicts the "
            "next second better.</p>")


def model_figure(path: Path, src: RecordSource, noise_N: float) -> bool:
    """The chosen class over time and each class's evidence per stretch, drawn faint where the
    stretch's force varied by less than :data:`~mmtele.analysis.model_choice.MEANINGFUL_NOISE`
    times the sensor's noise ``noise_N`` [N] (the metrics leave those out); False (no figure)
    without ``select``."""
    names = ("t", "model_hat", *EVIDENCE.values(), "F1_filt", "x_filt")
    if not all(n in src.columns for n in names):
        return False
    # a block at a time first: without select the evidence is NaN throughout, and loading the
    # whole record to find that out took an hour-long run's report from 350 to 756 MB
    if not any(np.isfinite(blk).any() for blk in src.blocks(list(EVIDENCE.values()))):
        return False
    data = src.load(names)
    t, model = data[:, 0], data[:, 1]
    ev = data[:, 2:5]
    fig, axes = plt.subplots(3, 1, figsize=(11, 6.5), dpi=DPI, sharex=True,
                             gridspec_kw={"height_ratios": [2, 1, 2]})
    axes[0].plot(t[::10], data[::10, 5], color="0.3", lw=0.7)
    axes[0].set_ylabel("F1 filtered [N]")
    axes[0].set_title("the contact model's class: the finger force, the class in use, and each "
                      "class's share of the next second it predicted")
    axes[1].step(t[::10], model[::10], where="post", color="k", lw=1.0)
    axes[1].set_yticks(list(CLASSES), [_LABEL[n].split(" ")[0] for n in CLASSES.values()])
    axes[1].set_ylabel("in use")
    cols = {n: data[:, i] for i, n in enumerate(names)}
    closed = stretches(cols)
    change = np.array([r for _, r in closed], dtype=np.int64)
    counted = np.array([meaningful(cols, a, r, noise_N) for a, r in closed], dtype=bool)
    for j, name in enumerate(CLASSES.values()):
        if not change.size:
            break
        v = np.clip(ev[change, j], -1.0, 1.0)
        axes[2].plot(t[change], v, "-", lw=0.5, color=_COLOR[name], alpha=0.35)
        axes[2].plot(t[change[counted]], v[counted], ".", ms=5, color=_COLOR[name],
                     label=_LABEL[name])
        axes[2].plot(t[change[~counted]], v[~counted], ".", ms=4, color=_COLOR[name],
                     alpha=0.25)
    axes[2].set_ylim(-1.05, 1.05)
    axes[2].set_ylabel("predicted, frozen [-]\n(clipped at -1; faint: force\nat noise level)")
    axes[2].set_xlabel("t [s]")
    axes[2].legend(fontsize=7, loc="lower right")
    for ax in axes:
        ax.grid(alpha=0.3)
    fig.tight_layout()
    save_png(fig, path)
    plt.close(fig)
    return True
