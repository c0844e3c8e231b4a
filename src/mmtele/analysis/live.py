"""A live run's own health, from the two sides' clocks and counters (``metrics["live"]``):
the verdict ``mmtele teleop`` prints, and the report's section with each side's timing and the
link's losses and fades."""

from __future__ import annotations

import html
import math
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray


def merge_sides(out: Path) -> tuple[dict[str, Any], Any, Any, Any, int]:
    """A live run folder's two records as one: each side's summary (``<side>.json``), each
    side's record (``robot.parquet``, ``operator.parquet``, as
    :class:`~mmtele.analysis.source.ParquetSource`), and ``timeseries.parquet`` written from
    them, the robot side's row with the operator side's columns filled in, over the ``n`` ticks
    both recorded."""
    import json

    from mmtele.analysis.source import ParquetSource
    from mmtele.analysis.timeseries import TimeseriesWriter
    from mmtele.record import COLUMNS

    sides = {w: json.loads((out / f"{w}.json").read_text(encoding="utf-8"))
             for w in ("operator", "robot")}
    robot_src, op_src = ParquetSource(out / "robot.parquet"), ParquetSource(
        out / "operator.parquet")
    n = min(robot_src.n_rows, op_src.n_rows)
    cols = tuple(COLUMNS)
    merged_w = TimeseriesWriter(out / "timeseries.parquet", cols)
    for r_blk, o_blk in zip(robot_src.blocks(cols, 0, n), op_src.blocks(cols, 0, n),
                            strict=True):
        blk = r_blk.copy()  # the operator side's columns beside the robot side's
        fill = np.isnan(blk).all(axis=0) & ~np.isnan(o_blk).all(axis=0)
        blk[:, fill] = o_blk[:, fill]
        merged_w.append(blk)
    merged_w.close()
    return sides, robot_src, op_src, ParquetSource(out / "timeseries.parquet"), n


def compare_estimates(live_last: NDArray[np.float64],
                      sim_last: NDArray[np.float64]) -> dict[str, dict[str, float | None]]:
    """The live run's last estimates of K, B, n and the mass against an in-process run's of the
    same scenario and link (``live_last``, ``sim_last``: each one's last record row): both, the
    in-process estimator's own standard deviation (its window's Cramer-Rao bound: how far two
    runs on other noise may differ), and the difference in percent and in those deviations."""
    from mmtele.record import COLUMNS

    idx = {c: i for i, c in enumerate(COLUMNS)}

    def final(row: NDArray[np.float64], name: str) -> float:
        return float(row[idx[name]])

    estimates: dict[str, dict[str, float | None]] = {
        p: {"live": final(live_last, f"{p}_hat"), "in_process": final(sim_last, f"{p}_hat"),
            "std": final(sim_last, f"{std}_std_hat")}
        for p, std in (("K", "K"), ("B", "B"), ("n", "n"), ("m_x", "m"))}
    for v in estimates.values():
        live, ref, sd = float(v["live"] or 0.0), float(v["in_process"] or 0.0), v["std"]
        v["difference_pct"] = 100.0 * (live - ref) / abs(ref)
        v["difference_in_std"] = (live - ref) / sd if sd is not None and math.isfinite(sd) \
            and sd > 0.0 else None
    return estimates


def link_sequences(op_src: Any, robot_src: Any, n: int,
                   skew: float = 0.0) -> dict[str, Any]:
    """What the link did, from both sides' records: packets sent, packets used on the other side
    (followed, rendered from), and how long each took from being sent to its first use [ms], by
    the two sides' own clocks (``t`` from each side's start; ``skew`` [s] is how much later the
    operator side started). Ticks would not do: a side whose clock starts afresh after a stall
    drops ticks, and its tick count falls behind the other's. ``op_src`` and
    ``robot_src`` are the two records (:class:`~mmtele.analysis.source.RecordSource`, the first
    ``n`` rows of each)."""
    names = ("t", "seq_cmd_tx", "seq_cmd_rx", "seq_param_tx", "seq_param_rx")
    c = {name: i for i, name in enumerate(names)}
    op, robot = op_src.load(names, 0, n), robot_src.load(names, 0, n)

    def used(tx_rec: np.ndarray, tx: str, rx_rec: np.ndarray, rx: str,
             offset: float) -> dict[str, Any]:
        sent = tx_rec[:, c[tx]]
        ok = np.isfinite(sent)
        order = np.argsort(sent[ok], kind="stable")
        s_seq = sent[ok][order].astype(np.int64)  # each number sent, in order, and when
        s_t = (tx_rec[ok, c["t"]] + offset)[order]
        got = rx_rec[:, c[rx]]
        first = np.isfinite(got) & np.concatenate(([True], got[1:] != got[:-1]))
        q = got[first].astype(np.int64)
        pos = np.searchsorted(s_seq, q, side="right") - 1  # the last sending of each
        known = (pos >= 0) & (s_seq[np.maximum(pos, 0)] == q) if s_seq.size else \
            np.zeros(q.size, bool)
        a = 1e3 * (rx_rec[first, c["t"]][known] - s_t[pos[known]])
        return {"sent": int(ok.sum()), "used": int(first.sum()),
                "used_but_not_sent": int(first.sum()) - int(known.sum()),
                "sent_to_use_p50_ms": float(np.median(a)) if a.size else None,
                "sent_to_use_p99_ms": float(np.percentile(a, 99)) if a.size else None}

    return {"commands": used(op, "seq_cmd_tx", robot, "seq_cmd_rx", skew),
            "parameters": used(robot, "seq_param_tx", op, "seq_param_rx", -skew)}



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
