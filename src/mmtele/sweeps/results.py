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


def write_report(out: Path, runs: list[Run], rows: list[dict[str, Any]]) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    keys = list(runs[0].values) if runs else []
    ok = [r for r in rows if r["status"] == "ok"]
    named = sorted({k for r in ok for k, v in r.items()
                    if FIGURED.match(k) and isinstance(v, float)})
    # a metric no run computed (its window lies outside the runs) gets no empty figure
    metrics = [k for k in named if any(math.isfinite(r.get(k, math.nan)) for r in ok)]
    unplotted = [k for k in named if k not in metrics]
    figs = out / "figures"
    figs.mkdir(exist_ok=True)
    for old in figs.glob("*.png"):  # the previous report's: a metric may have gone
        old.unlink()
    parts = [f"<h1>Sweep {html.escape(out.name)}</h1>",
             f"<p>{len(rows)} of {len(runs)} runs done, "
             f"{sum(r['status'] == 'failed' for r in rows)} failed.</p>"]
    for key in keys:
        xs_all = _axis(ok, key)
        numeric = all(isinstance(x, float) for x in xs_all)
        others = [k for k in keys if k != key]
        for m in metrics:
            fig, ax = plt.subplots(figsize=(5.5, 3.4))
            groups: dict[tuple[Any, ...], list[dict[str, Any]]] = {}
            for r in ok:
                groups.setdefault(tuple(r.get(f"sweep.{o}") for o in others), []).append(r)
            for label, g in groups.items():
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
                name = ", ".join(f"{o}={lv}" for o, lv in zip(others, label, strict=True))
                ax.plot(xpos, mean, marker="o", label=name or None)
                ax.fill_between(xpos, lo, hi, alpha=0.2)
                if not numeric:
                    ax.set_xticks(xpos, [str(x) for x in order], rotation=20)
            ax.set_xlabel(key + (" [SI]" if numeric and any(
                f"sweep.{key}.si" in r for r in ok) else ""))
            ax.set_ylabel(m.removeprefix("headline."))
            if others:
                ax.legend(fontsize=7)
            fig.tight_layout()
            name = f"{key}--{m.removeprefix('headline.')}.png".replace("/", "_")
            fig.savefig(figs / name, dpi=90)
            plt.close(fig)
            parts.append(f'<img src="figures/{html.escape(name)}" alt="{html.escape(m)}">')
    if unplotted:
        parts.append("<p>Not computed in these runs (their windows lie outside the runs): "
                     + ", ".join(html.escape(k) for k in unplotted) + ".</p>")
    parts.append("<p>Every metric of every run is in <code>results.parquet</code>.</p>")
    failed = [r for r in rows if r["status"] == "failed"]
    if failed:
        parts.append("<h2>Failed runs</h2><ul>" + "".join(
            f"<li>{html.escape(r['run'])}: {html.escape(r['error'])}</li>" for r in failed)
            + "</ul>")
    (out / "report.html").write_text("<!doctype html><meta charset=utf-8><body>"
                                     + "\n".join(parts) + "</body>", encoding="utf-8")


__all__ = ["collect", "write_report", "write_results", "write_table"]
