"""The sweep's table and report, rebuilt from the runs recorded under ``done/``.

``results.parquet``: one row per run of the spec (in the spec's order), its swept values, seed,
status, wall time and every metric flattened (:mod:`mmtele.sweeps.table`). ``report.html``: for
each headline metric (and each window's flexible model error and final mass error) that some run
computed, a figure against each swept key: the mean over seeds and their spread
(minimum to maximum), one line per value of the other swept keys.
"""

from __future__ import annotations

import html
import json
import math
import re
from pathlib import Path
from typing import Any

import numpy as np

from mmtele.sweeps.spec import Run
from mmtele.sweeps.table import row, si_value

FIGURED = re.compile(r"^(headline\.[a-z_]+|flexible\.[^.]+\.mean_error_vs_measured_pct"
                     r"|inertial\.x\.[^.]+\.mass_error_pct\.final)$")
"""The metrics the report draws: the headline, and per analysis window the flexible model's
error and the final mass error (x axis); the table has every metric."""


def collect(out: Path, runs: list[Run]) -> list[dict[str, Any]]:
    """The rows of the runs of ``runs`` that are done, in order."""
    rows = []
    for r in runs:
        p = out / "done" / f"{r.key}.json"
        if not p.is_file():
            continue
        try:
            d = json.loads(p.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            continue  # a damaged record: the run counts as not done, and runs again
        base = row(r.values, r.seed, r.key, d.get("metrics") or {})
        base["status"] = "ok" if d.get("ok") else "failed"
        base["error"] = d.get("error", "")
        base["wall_s"] = float(d.get("wall_s", math.nan))
        rows.append(base)
    return rows


def write_table(path: Path, rows: list[dict[str, Any]]) -> None:
    import pyarrow as pa
    import pyarrow.parquet as pq

    names: list[str] = []
    for r in rows:
        for k in r:
            if k not in names:
                names.append(k)
    cols = {}
    for k in names:
        vals = [r.get(k) for r in rows]
        if all(v is None or isinstance(v, float) for v in vals):
            cols[k] = pa.array([math.nan if v is None else v for v in vals], pa.float64())
        else:
            cols[k] = pa.array(["" if v is None else str(v) for v in vals], pa.string())
    tmp = path.with_suffix(".tmp")
    pq.write_table(pa.table(cols), tmp)
    tmp.replace(path)


def write_results(out: Path, runs: list[Run]) -> list[dict[str, Any]]:
    rows = collect(out, runs)
    write_table(out / "results.parquet", rows)
    write_report(out, runs, rows)
    return rows


def _axis(rows: list[dict[str, Any]], key: str) -> list[Any]:
    si = f"sweep.{key}.si"
    return [r.get(si, r.get(f"sweep.{key}")) for r in rows]


def _si_unit(rows: list[dict[str, Any]], key: str) -> str:
    """The SI unit of a swept key, from the unit its values were written in (``50 ms``: s);
    empty for a plain number or a name."""
    from mmtele.units import UNITS

    for r in rows:
        v = r.get(f"sweep.{key}")
        if isinstance(v, str) and " " in v.strip():
            unit = v.strip().split()[-1]
            for table in UNITS.values():
                if unit in table:
                    return next(u for u, f in table.items() if f == 1.0)
    return ""


def _zipped(keys: list[str], rows: list[dict[str, Any]]) -> list[list[str]]:
    """The swept keys in groups that move together (a ``zip``: each one's value fixes the
    others' in every run), so that a group is drawn as one axis."""
    groups: list[list[str]] = []
    for k in keys:
        for g in groups:
            pairs = {(str(r.get(f"sweep.{g[0]}")), str(r.get(f"sweep.{k}"))) for r in rows}
            firsts = {a for a, _ in pairs}
            seconds = {b for _, b in pairs}
            if len(pairs) == len(firsts) == len(seconds):
                g.append(k)
                break
        else:
            groups.append([k])
    return groups


def _rounded(v: Any) -> str:
    """A swept value as a reader wants it: a number to four significant digits, its unit kept
    (``0.15000000000000002 s``: ``0.15 s``)."""
    if isinstance(v, float):
        return f"{v:.4g}"
    if isinstance(v, str):
        head, _, unit = v.strip().partition(" ")
        try:
            return f"{float(head):.4g}" + (f" {unit}" if unit else "")
        except ValueError:
            return v
    return str(v)


def _metric_label(m: str) -> str:
    """A metric's axis label, with its unit by name."""
    name = m.removeprefix("headline.")
    for suffix, unit in (("_pct", "%"), ("_s", "s"), ("_kg", "kg"), ("_N", "N"), ("_mm", "mm")):
        if name.endswith(suffix):
            return f"{name.removesuffix(suffix).replace('_', ' ')} [{unit}]"
    return name.replace("_", " ")


def _draw_group(ax: Any, g: list[dict[str, Any]], key: str, m: str, numeric: bool,
                others: list[str], label: tuple[Any, ...]) -> None:
    """One line of a sweep's figure: metric ``m`` over the runs ``g`` (one value of the other
    keys, ``label``) along ``key``, the mean over seeds and its spread, minimum to maximum."""
    xs = _axis(g, key)
    order = sorted(set(xs), key=lambda v: (si_value(v) or 0.0) if not numeric
                   else v)
    mean, lo, hi = [], [], []
    for x in order:
        v = np.array([r[m] for r, xx in zip(g, xs, strict=True) if xx == x],
                     dtype=float)
        v = v[np.isfinite(v)]
        mean.append(v.mean() if v.size else np.nan)
        lo.append(v.min() if v.size else np.nan)
        hi.append(v.max() if v.size else np.nan)
    xpos = order if numeric else list(range(len(order)))
    name = ", ".join(f"{o} = {_rounded(lv)}" for o, lv in zip(others, label,
                                                               strict=True))
    if numeric:  # a line and a band along a numeric axis
        ax.plot(xpos, mean, marker="o", label=name or None)
        ax.fill_between(xpos, lo, hi, alpha=0.2)
    else:  # categories: a point and its spread each, nothing drawn between
        m_arr, lo_arr, hi_arr = (np.asarray(a, dtype=float) for a in (mean, lo, hi))
        ax.errorbar(xpos, m_arr, yerr=[m_arr - lo_arr, hi_arr - m_arr], fmt="o",
                    capsize=3, label=name or None)
    if numeric:
        ax.set_xticks(order, [f"{x:.4g}" for x in order])
    else:
        ax.set_xticks(xpos, [_rounded(x) for x in order], rotation=20)


def write_report(out: Path, runs: list[Run], rows: list[dict[str, Any]]) -> None:
    """``report.html``: per group of swept keys (zipped keys as one axis) and metric, the mean
    over seeds and the spread, one line per value of the other keys; in the style sheet of every
    mmtele report, the axes' units by name, values rounded, legends beside the plot."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from mmtele.analysis.style import CSS

    keys = list(runs[0].values) if runs else []
    ok = [r for r in rows if r["status"] == "ok"]
    named = sorted({k for r in ok for k, v in r.items()
                    if FIGURED.match(k) and isinstance(v, float)})
    # a metric no run computed (its window lies outside the runs) gets no empty figure
    metrics = [k for k in named if any(math.isfinite(r.get(k, math.nan)) for r in ok)]
    figs = out / "figures"
    figs.mkdir(exist_ok=True)
    for old in figs.glob("*.png"):  # the previous report's: a metric may have gone
        old.unlink()
    parts = [f"<h1>Sweep {html.escape(out.name)}</h1>",
             f"<p>{len(rows)} of {len(runs)} runs done, "
             f"{sum(r['status'] == 'failed' for r in rows)} failed. Each figure: the mean over "
             "the seeds (line) and their spread, minimum to maximum (band).</p>"]
    groups_of_keys = _zipped(keys, ok)
    for gi, group in enumerate(groups_of_keys):
        key = group[0]
        xs_all = _axis(ok, key)
        numeric = all(isinstance(x, float) for x in xs_all)
        others = [g[0] for gj, g in enumerate(groups_of_keys) if gj != gi]
        unit = _si_unit(ok, key)
        xlabel = " = ".join(group) + (f" [{unit}]" if unit and numeric else "")
        for m in metrics:
            fig, ax = plt.subplots(figsize=(7.5, 3.4))
            groups: dict[tuple[Any, ...], list[dict[str, Any]]] = {}
            for r in ok:
                groups.setdefault(tuple(r.get(f"sweep.{o}") for o in others), []).append(r)
            for label, g in groups.items():
                _draw_group(ax, g, key, m, numeric, others, label)
            ax.set_xlabel(xlabel)
            ax.set_ylabel(_metric_label(m))
            ax.grid(alpha=0.3)
            if others:
                ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0),
                          borderaxespad=0.0)
            name = f"{key}--{m.removeprefix('headline.')}.png".replace("/", "_")
            fig.savefig(figs / name, dpi=90, bbox_inches="tight")
            plt.close(fig)
            parts.append(f'<figure><img src="figures/{html.escape(name)}" '
                         f'alt="{html.escape(m)}"><figcaption>{html.escape(m)} against '
                         f'{html.escape(xlabel)}</figcaption></figure>')
    parts.append("<p>Every metric of every run is in <code>results.parquet</code>; the figures "
                 "show the headline metrics the runs computed.</p>")
    failed = [r for r in rows if r["status"] == "failed"]
    if failed:
        parts.append("<h2>Failed runs</h2><ul>" + "".join(
            f"<li>{html.escape(r['run'])}: {html.escape(r['error'])}</li>" for r in failed)
            + "</ul>")
    (out / "report.html").write_text(
        f"<!doctype html><html lang='en'><head><meta charset='utf-8'><title>mmtele sweep "
        f"{html.escape(out.name)}</title><style>{CSS}</style></head><body>"
        + "\n".join(parts) + "</body></html>", encoding="utf-8")


__all__ = ["collect", "write_report", "write_results", "write_table"]
