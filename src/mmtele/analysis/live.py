"""A live run's own health, from the two sides' clocks and counters (``metrics["live"]``):
the verdict ``mmtele teleop`` prints, and the report's section with each side's timing and the
link's losses and fades."""

from __future__ import annotations

import html
from typing import Any

SIDES = (("robot", "robot side"), ("operator", "operator side"))
"""The sides' keys in a live run's summary, and their names."""


def verdict(s: dict[str, Any]) -> str:
    """One line: ticks within their period, the link's health, and whether a fade was seen."""
    clocks = {k: s["sides"][k]["clock"] for k in ("robot", "operator")}
    missed = {k: c["missed_deadlines"] / max(c["ticks"], 1) for k, c in clocks.items()}
    loss = s["sides"]["operator"].get("link_loss", {})
    losses = int(loss.get("losses_detected", 0))
    ticks = ("ticks within their period" if max(missed.values()) < 0.01 else
             "ticks late: " + ", ".join(f"{k} missed {100 * v:.1f} %" for k, v in missed.items()))
    done = [int(v) for v in loss.get("fade_after_detection_ticks") or [] if v is not None]
    faded = [v for v in done if v > 0]  # from a force: a fade that ran
    idle = len(done) - len(faded)  # the force was already zero (still fading in)
    early = losses - len(done)  # the link came back before the force had reached zero
    parts = []
    if faded:
        parts.append(f"{len(faded)} faded to zero (detection to zero force at most "
                     f"{max(faded)} ticks)")
    if idle:
        parts.append(f"{idle} while the force was still zero")
    if early:
        parts.append(f"{early} came back before the fade reached zero")
    link = "link healthy" if losses == 0 else f"link lost {losses} time(s): " + ", ".join(parts)
    fade = ("fade tested" if faded else
            "fade started, not completed (the link came back first)" if losses else
            "fade not tested (the link never dropped; kill a side to test it)")
    return f"verdict: {ticks}; {link}; {fade}"


def live_section(metrics: dict[str, Any]) -> str:
    """The report's section of a live run: per side its ticks, missed deadlines and lateness,
    the link's sequences and losses, and the verdict."""
    s = metrics.get("live")
    if not isinstance(s, dict) or "sides" not in s:
        return ""
    rows = []
    for key, name in SIDES:
        c = (s["sides"].get(key) or {}).get("clock") or {}
        if not c:
            continue
        n = max(int(c.get("ticks", 0)), 1)
        missed = int(c.get("missed_deadlines", 0))
        rows.append(f"<tr><td>{name}</td><td>{c.get('ticks')}</td>"
                    f"<td>{missed} ({100 * missed / n:.2f} %)"
                    f"</td><td>{c['lateness']['p50_us']:.0f} / {c['lateness']['p99_us']:.0f} / "
                    f"{c['lateness']['max_us']:.0f}</td><td>{c['cpu_cost']['p50_us']:.0f} / "
                    f"{c['cpu_cost']['p99_us']:.0f} / {c['cpu_cost']['max_us']:.0f}</td></tr>")
    link = []
    for kind, v in (s.get("link") or {}).items():
        p50, p99 = v.get("sent_to_use_p50_ms"), v.get("sent_to_use_p99_ms")
        link.append(f"<tr><td>{html.escape(kind)}</td><td>{v.get('sent')}</td>"
                    f"<td>{v.get('used')}</td><td>"
                    + (f"{p50:.1f} / {p99:.1f}" if p50 is not None and p99 is not None else "-")
                    + "</td></tr>")
    loss = (s["sides"].get("operator") or {}).get("link_loss") or {}
    return f"""<h2>The live run's own health</h2>
<p><b>{html.escape(verdict(s))}</b></p>
<table><tr><th>side</th><th>ticks</th><th>missed deadlines</th><th>lateness p50 / p99 / max
[us]</th><th>CPU per tick p50 / p99 / max [us]</th></tr>{"".join(rows)}</table>
<table><tr><th>link</th><th>sent</th><th>used</th><th>sent to first use p50 / p99 [ms]</th></tr>
{"".join(link)}</table>
<p>Link losses the operator side detected: {int(loss.get("losses_detected", 0))}; recovered
at {html.escape(", ".join(f"{v:.2f} s" for v in loss.get("recovered_s") or [])) or "-"}.</p>"""


__all__ = ["SIDES", "live_section", "verdict"]
