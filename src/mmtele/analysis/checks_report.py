"""The report's sections on what needs no truth: the checks of :mod:`mmtele.analysis.validation`,
and, for a replay, the recording itself (its conventions, the phases found in it, and what the
replay did about them)."""

from __future__ import annotations

import html
import math
from typing import Any


def _pct(v: Any) -> str:
    return "-" if v is None or not math.isfinite(v) else f"{v:.1f} %"


def validation_section(metrics: dict[str, Any]) -> str:
    """Out-of-sample prediction and residual whiteness of each estimate (and of the estimators
    beside, if any)."""
    sets = [(metrics.get("estimators", {}), metrics.get("validation"))]
    if "beside" in metrics:
        sets.append((metrics["beside"]["estimators"], metrics["beside"].get("validation")))
    rows = []
    spacing, stretch = 0.0, 0.0
    for methods, v in sets:
        if not v:
            continue
        stretch, spacing = v["stretch_s"], v["residual_spacing_s"]
        for kind, label, method in (("flexible", "flexible, finger 1", methods.get("flexible")),
                                    ("inertial_x", "inertial, x", methods.get("inertial"))):
            r = v[kind]
            iqr = r["predicted_explained_iqr_pct"]
            white = r["residual_white_at_5pct"]
            q = r["ljung_box_q"]
            rows.append(
                f"<tr><td>{label}</td><td><code>{html.escape(str(method))}</code></td>"
                f"<td>{_pct(r['predicted_explained_median_pct'])}</td>"
                f"<td>{_pct(iqr[0])} to {_pct(iqr[1])}</td><td>{r['stretches']}</td>"
                f"<td>{'-' if not math.isfinite(q) else f'{q:.4g}'}</td>"
                f"<td>{'-' if white is None else ('white' if white else 'not white')}</td>"
                "</tr>")
    if not rows:
        return ""
    return f"""<h2>Checks that need no truth</h2>
<p>What a recording from a rig can be judged by. <b>Out of sample:</b> each {stretch:g} s
stretch's force predicted from the parameters held at the end of the stretch before, which were
fitted without it, as the share of its variation the prediction follows (median and interquartile
range over the stretches). <b>Whiteness:</b> the Ljung-Box test of what the estimate leaves over,
one sample per {1e3 * spacing:g} ms; a residual that is not white holds force the model does not
explain (with the grip held, the object's shift).</p>
<table><tr><th>force</th><th>estimator</th><th>next stretch predicted, median</th>
<th>interquartile range</th><th>stretches</th><th>Ljung-Box Q</th><th>residual at 5 %</th></tr>
{"".join(rows)}
</table>"""


def recording_section(metrics: dict[str, Any]) -> str:
    """For a replay: the conventions assumed, the phases found in the data and the notes."""
    r = metrics.get("replay")
    if not r or "phases" not in r:
        return ""
    ph, conv = r["phases"], r["conventions"]

    def at(v: Any) -> str:
        return "none found" if v is None else f"{v:.3f} s"

    onset = ("the recording starts in contact" if ph["in_contact_at_start"]
             else at(ph["contact_s"]))
    notes = "".join(f"<li>{html.escape(n)}</li>" for n in r.get("notes", []))
    clock = ("the scenario the recording carries (its own clock)" if r.get("own_clock")
             else "the phases found in the data")
    return f"""<h2>The recording</h2>
<p>Conventions assumed: the wrist force is the force on the
{html.escape(conv['wrist_force'])}{" (as mmtele records it)" if conv['wrist_force'] == 'object'
else " (negated into the force on the object)"}; the finger-force sensor sits on the
{html.escape(conv['finger_side'])} side of the closing axis. Phases found in the data, in the
recording's own time: contact
onset {onset}{'' if ph['w0_m'] is None else f" (grip width {1e3 * ph['w0_m']:.2f} mm)"},
lift-off {at(ph['liftoff_s'])}, first motion {at(ph['motion_s'])}. The analysis windows and the
convergence times follow {clock}.</p>
{f"<ul>{notes}</ul>" if notes else ""}"""


__all__ = ["recording_section", "validation_section"]
