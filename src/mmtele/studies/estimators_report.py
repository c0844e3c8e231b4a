"""Figures and HTML of ``mmtele study estimators``."""

from __future__ import annotations

import html
import math
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from mmtele.analysis.style import CSS  # noqa: E402
from mmtele.studies import took  # noqa: E402

COLORS = {"thesis/thesis": "#7f7f7f", "gauss_newton/mass_bias": "#d62728",
          "double_stage/mass_bias": "#1f77b4", "kelvin_voigt/mass_bias": "#2ca02c"}
DPI = 110


def _fmt(v: Any, digits: int = 2, unit: str = "") -> str:
    if v is None or not isinstance(v, int | float) or not math.isfinite(v):
        return "&ndash;"
    if abs(v) >= 1e4:
        return f"{v:.2e}{unit}"
    return f"{v:.{digits}f}{unit}"


def _sig(v: Any, digits: int = 3) -> str:
    """``digits`` significant digits, for spreads that span decades (a std of 2e-6)."""
    if v is None or not isinstance(v, int | float) or not math.isfinite(v):
        return "&ndash;"
    return f"{v:.{digits}g}"


def _traces_figure(path: Path, traces: dict[str, Any], title: str, window: tuple[float, float],
                   truth: dict[str, float]) -> None:
    fig, axes = plt.subplots(1, 3, figsize=(13, 3.8), dpi=DPI)
    for name, tr in traces.items():
        t = tr["t"]
        m = (t >= window[0]) & (t <= window[1])
        color = COLORS.get(name, "k")
        axes[0].plot(t[m], tr["K_hat"][m], color=color, lw=1.0, label=name)
        axes[1].plot(t[m], tr["n_hat"][m], color=color, lw=1.0)
        axes[2].plot(t[m], tr["m_x_hat"][m], color=color, lw=1.0)
    any_tr = next(iter(traces.values()))
    tt = any_tr["t"]
    mm = (tt >= window[0]) & (tt <= window[1])
    axes[0].plot(tt[mm], any_tr["K_true"][mm], "k--", lw=0.8, label="truth")
    axes[1].axhline(truth["n"], color="k", ls="--", lw=0.8)
    axes[2].axhline(truth["m"], color="k", ls="--", lw=0.8)
    axes[0].set_yscale("log")
    axes[0].set_ylabel("K [N/m^n]")
    axes[1].set_ylabel("n [-]")
    axes[1].set_ylim(0.5, 2.6)
    axes[2].set_ylabel("m [kg] (x axis for the thesis)")
    axes[2].set_ylim(0.0, 0.7)
    for ax in axes:
        ax.set_xlabel("t [s]")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


GOOD_PCT = {"K": 2.0, "n": 2.0, "B": 10.0, "m": 1.0}
"""The dotted line of the error chart: the error [%] below which an estimate counts as good (B
is the least determined, so its line sits higher)."""
ERR_FLOOR, ERR_CEIL = 1e-2, 1e4
"""The error chart's axis [%]; a bar past its end is labelled with its value."""


def _judged(v: Any, param: str) -> str:
    """A final-error cell, marked good within :data:`GOOD_PCT` and bad past ten times it."""
    cls = ""
    if isinstance(v, int | float) and math.isfinite(v):
        cls = ("good" if abs(v) <= GOOD_PCT[param] else
               "bad" if abs(v) > 10.0 * GOOD_PCT[param] else "")
    return f"<td class='{cls}'>{_fmt(v)}</td>" if cls else f"<td>{_fmt(v)}</td>"


def _errors_figure(path: Path, cases: dict[str, Any]) -> None:
    labels = list(cases)
    methods = list(next(iter(cases.values())))
    params = [("K_final_error_pct", "K"), ("n_final_error_pct", "n"), ("B_final_error_pct", "B"),
              ("mass_final_error_pct", "m")]
    fig, axes = plt.subplots(1, 4, figsize=(15, 4.6), dpi=DPI, sharey=True)
    y = np.arange(len(labels))
    h = 0.8 / len(methods)
    for ax, (key, pname) in zip(axes, params, strict=True):
        for i, meth in enumerate(methods):
            vals = np.array([abs(cases[c][meth][key]) if math.isfinite(cases[c][meth][key])
                             else np.nan for c in labels])
            yy = y + (i - len(methods) / 2 + 0.5) * h
            ax.barh(yy, np.clip(vals, ERR_FLOOR, ERR_CEIL), height=h,
                    color=COLORS.get(meth, "k"), label=meth)
            for yv, v in zip(yy, vals, strict=True):  # beyond the axis: say by how much
                if np.isfinite(v) and v > ERR_CEIL:
                    ax.text(ERR_CEIL * 0.8, yv, f"{v:.0e}", ha="right", va="center",
                            fontsize=6, color="w")
        ax.set_xscale("log")
        ax.set_xlim(ERR_FLOOR, ERR_CEIL)
        ax.axvline(GOOD_PCT[pname], color="k", ls=":", lw=0.9,
                   label="good: within this" if pname == "m" else None)
        ax.set_title(f"|{pname} error| at the end [%]; good < {GOOD_PCT[pname]:g} %",
                     fontsize=9)
        ax.grid(alpha=0.3, axis="x")
    axes[0].set_yticks(y, labels)
    axes[0].invert_yaxis()
    axes[-1].legend(fontsize=7, loc="lower right")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def _section(rows: list[str], body: str) -> str:
    """A section's table, or one line saying that this study did not run it (a quick study
    runs neither the efficiency seeds nor the references): never an empty table."""
    if rows:
        return body
    return ("<p class='note'>Not run in this study (a quick one runs two cases and two "
            "estimators only; <code>mmtele study estimators</code> runs it).</p>")


def _noise_figure(path: Path, cases: dict[str, Any]) -> None:
    levels = [("noise x0.5", 0.5), ("grip squeezed", 1.0), ("noise x2", 2.0), ("noise x4", 4.0)]
    methods = list(cases["grip squeezed"])
    fig, axes = plt.subplots(1, 3, figsize=(13, 3.8), dpi=DPI)
    for meth in methods:
        k = [lv for _, lv in levels]
        K = [abs(cases[c][meth]["K_final_error_pct"]) for c, _ in levels]
        F = [cases[c][meth]["flexible_model_error_pct"].get("slow", np.nan) for c, _ in levels]
        Fi = [cases[c][meth]["inertial_model_error_pct"].get("slow", np.nan) for c, _ in levels]
        for ax, v in zip(axes, (K, F, Fi), strict=True):
            arr = np.asarray(v, dtype=float)
            floor = arr <= 1e-4  # a zero on a log axis: drawn at the floor, hollow, and said
            ax.loglog(k, np.clip(arr, 1e-4, None), "-", color=COLORS.get(meth, "k"), label=meth)
            ax.loglog(np.asarray(k)[~floor], arr[~floor], "o", color=COLORS.get(meth, "k"))
            if floor.any():
                ax.loglog(np.asarray(k)[floor], np.full(int(floor.sum()), 1e-4), "o",
                          mfc="none", color=COLORS.get(meth, "k"))
                ax.text(0.02, 0.02, "hollow: 1e-4 % or less (0 on a log axis)",
                        transform=ax.transAxes, fontsize=7, color="0.4")
    for ax, title in zip(axes, ("|K error| at the end [%]", "finger model force error, slow [%]",
                                "wrist model force error, slow [%]"), strict=True):
        ax.set_xlabel("noise, times the default")
        ax.set_title(title)
        ax.grid(alpha=0.3, which="both")
    axes[0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def _study_figures(out_dir: Path, cases: dict[str, Any],
                   traces: dict[str, dict[str, Any]]) -> list[str]:
    """The study's figures, drawn for the cases it ran; their file names."""
    truth = {"n": 1.5, "m": 0.305}
    figs = []
    if "grip squeezed" in traces:
        _traces_figure(out_dir / "convergence_squeeze.png", traces["grip squeezed"],
                       "grip squeezed: the first 30 s", (0.0, 30.0), truth)
        figs.append("convergence_squeeze.png")
    if "grip held" in traces:
        _traces_figure(out_dir / "held_grip.png", traces["grip held"],
                       "grip held: the whole run", (0.0, 150.0), truth)
        figs.append("held_grip.png")
    if "stiffness step" in traces:
        _traces_figure(out_dir / "stiffness_step.png", traces["stiffness step"],
                       "stiffness step at 75 s", (70.0, 85.0), truth)
        figs.append("stiffness_step.png")
    _errors_figure(out_dir / "parameter_errors.png", cases)
    figs.append("parameter_errors.png")
    if all(c in cases for c in ("noise x0.5", "noise x2", "noise x4")):
        _noise_figure(out_dir / "noise_sweep.png", cases)
        figs.append("noise_sweep.png")
    return figs


def _case_rows(cases: dict[str, Any]) -> list[str]:
    """The cases table: one row per case and method."""
    rows = []
    for label, methods in cases.items():
        for name, v in methods.items():
            fl, il = v["flexible_model_error_pct"], v["inertial_model_error_pct"]
            fm = v["flexible_variation_followed_pct"]
            im = v["inertial_variation_followed_pct"]
            ch = v.get("change_0") or {}
            ident = v.get("identifiable_fraction") or {}
            rows.append(
                f"<tr><td>{html.escape(label)}</td><td>{html.escape(name)}</td>"
                f"{_judged(v['K_final_error_pct'], 'K')}{_judged(v['n_final_error_pct'], 'n')}"
                f"{_judged(v['B_final_error_pct'], 'B')}"
                f"<td>{_fmt(fl.get('fast'))} / {_fmt(fl.get('slow'))}</td>"
                f"<td>{_fmt(fm.get('fast'))} / {_fmt(fm.get('slow'))}</td>"
                f"<td>{_fmt(v['K_convergence_2pct_s'], 1)}</td>"
                f"<td>{_fmt(ch.get('K_reconvergence_s'), 2)}</td>"
                f"<td>{_fmt(ident.get('K'), 2)}</td>"
                f"{_judged(v['mass_final_error_pct'], 'm')}"
                f"<td>{_fmt(il.get('fast'))} / {_fmt(il.get('slow'))}</td>"
                f"<td>{_fmt(im.get('fast'))} / {_fmt(im.get('slow'))}</td>"
                f"<td>{_fmt(v['mass_convergence_1pct_s'], 2)}</td></tr>")
    return rows


def _efficiency_rows(efficiency: dict[str, Any]) -> list[str]:
    """Each method's spread against the Cramer-Rao bound."""
    eff_rows = []
    for name, res in efficiency.items():
        if name == "bound_notes":
            continue
        for p, e in res.items():
            eff_rows.append(
                f"<tr><td>{html.escape(name)}</td><td>{p}</td><td>{_sig(e['mean'], 5)}</td>"
                f"<td>{_sig(e['bias_pct'])}</td><td>{_sig(e['std'])}</td>"
                f"<td>{_sig(e['crlb_std'])}</td><td>" + (
                    f"<b>{_fmt(e['efficiency'], 2)}</b> &plusmn; "
                    f"{_fmt(e['efficiency'] * e['efficiency_rel_uncertainty'], 2)}"
                    if math.isfinite(e["efficiency"]) else
                    f"not estimated ({e['seeds']} seeds, fewer than {e['min_seeds']})")
                + "</td></tr>")
    return eff_rows


def _reference_rows(references: dict[str, Any]) -> list[str]:
    """Each outside implementation's distance from batch least squares."""
    ref_rows = []

    def ref_cell(e: dict[str, Any], impl: str) -> str:
        diff = _fmt(e.get(f"{impl}_max_rel_diff"), 2)
        secs = e.get(f"{impl}_s")
        return f"<td>{diff}{'' if secs is None else f' ({secs:.2f} s)'}</td>"

    for name, e in references.items():
        ref_rows.append(f"<tr><td>{html.escape(name)}</td>"
                        + "".join(ref_cell(e, impl) for impl in ("mmtele", "padasip",
                                                                 "statsmodels"))
                        + "</tr>")
    return ref_rows


def _bound_rows(cases: dict[str, Any]) -> list[str]:
    """The slow band's wrist model error against its bounds."""
    bound_rows = []
    for c, ms in cases.items():
        for m, v in ms.items():
            if v.get("inertial_model_error_bound_slow_pct") is None or not m.startswith("gauss"):
                continue
            bound_rows.append(
                f"<tr><td>{html.escape(c)}</td><td>{html.escape(m)}</td>"
                f"<td>{_fmt(v['inertial_model_error_pct'].get('slow'), 3)}</td>"
                f"<td>{_fmt(v.get('inertial_model_error_bound_all_data_slow_pct'), 3)}</td>"
                f"<td>{_fmt(v.get('inertial_model_error_bound_slow_pct'), 3)}</td></tr>")
    return bound_rows


def _tables(results: dict[str, Any], eff_rows: list[str], bound_rows: list[str],
            ref_rows: list[str]) -> tuple[str, str, str]:
    """The efficiency, bound and reference sections, each with its note and table."""
    eff_html = _section(eff_rows, f"""<p>{results['seeds']} seeds of the squeezed grip, without
forgetting; the bound uses the true inputs and the sensors' white noise, so it is a lower bound
for estimators that see filtered, noisy inputs.</p>
<table><tr><th>method</th><th>parameter</th><th>mean</th><th>bias %</th><th>std</th>
<th>CRLB std</th><th>efficiency</th></tr>
{''.join(eff_rows)}
</table>
<p>{html.escape(results["efficiency"].get("bound_notes", {}).get("note", ""))}</p>""")
    bound_html = _section(bound_rows, f"""<p>The wrist model force error in the slow band, and the
errors the Cramer-Rao bound implies (<code>sqrt(2/pi) std(m) / m</code>) for an estimator that
uses all the data to the end of the band, and for one that keeps only the last
<code>1/(1 - lam)</code> samples (5 s):</p>
<table><tr><th>case</th><th>method</th><th>model force error, slow %</th>
<th>bound, all data %</th><th>bound, 5 s window %</th></tr>
{''.join(bound_rows)}
</table>""")
    ref_html = _section(ref_rows, f"""<p>Largest relative difference of each implementation's final
estimate from batch least squares (and its time) on the filtered data of one run of the squeezed
grip.</p>
<table><tr><th>regression</th><th>mmtele RLS</th><th>padasip FilterRLS</th>
<th>statsmodels RecursiveLS</th></tr>
{''.join(ref_rows)}
</table>""")
    return eff_html, bound_html, ref_html


def write_study_report(out_dir: Path, results: dict[str, Any],
                       traces: dict[str, dict[str, Any]]) -> Path:
    """Figures and ``report.html`` of the study."""
    cases = results["cases"]
    figs = _study_figures(out_dir, cases, traces)

    rows = _case_rows(cases)
    eff_rows = _efficiency_rows(results["efficiency"])
    ref_rows = _reference_rows(results["references"])
    bound_rows = _bound_rows(cases)
    imgs = "\n".join(f'<figure><img src="{f}" alt="{f}"><figcaption>{f}</figcaption></figure>'
                     for f in figs)
    th = results["thesis"]
    mujoco = ""
    if results.get("mujoco"):
        from mmtele.studies.mujoco_cases import table_html

        mujoco = table_html(results["mujoco"])
    eff_html, bound_html, ref_html = _tables(results, eff_rows, bound_rows, ref_rows)
    doc = f"""<!doctype html>
<html lang="en"><head><meta charset="utf-8"><title>mmtele study: estimators</title>
<style>{CSS}
td:nth-child(2) {{ text-align: left; }}
</style></head><body>
<h1>mmtele study: estimators</h1>
<p>Every estimator on every case, from the same initial guess (K = 50, B = 5, n = 1.3,
m = 0.5 kg). Errors are relative to the truth at the end of the run; "model force error" is
<code>mean|F(theta_hat, true state) - F_true| / RMS(F_true)</code> over the fast / slow window,
what a local model with these parameters would render; "variation followed" is
<code>1 - var(F - F_est) / var(F)</code> against the filtered measurement, the share of the
force's variation that the estimate follows (the thesis's measure divides by the RMS force, which
a constant grip force dominates). The thesis had {th['inertial_error_fast_pct']} % /
{th['inertial_error_slow_pct']} % (inertial) and {th['flexible_error_fast_pct']} % /
{th['flexible_error_slow_pct']} % (flexible) against measured, and its mass settled after
{th['mass_convergence_s']} s. {took(results)}</p>
<h2>Cases</h2>
<p class="note">Final errors marked <span class="good">good</span> within {GOOD_PCT['K']:g} %
(K, n), {GOOD_PCT['B']:g} % (B) and {GOOD_PCT['m']:g} % (m), and
<span class="bad">bad</span> past ten times that; a grip held makes K and n unidentifiable, so
their errors there say only where an estimator was left.</p>
<table><tr><th>case</th><th>method (flexible/inertial)</th><th>K err %</th><th>n err %</th>
<th>B err %</th><th>finger model force err %, fast / slow</th>
<th>finger force variation followed %, fast / slow</th>
<th>K to 2 % [s]</th><th>K re-converged after step [s]</th><th>K identifiable (fraction of run)</th>
<th>m err %</th><th>wrist model force err %, fast / slow</th>
<th>wrist force variation followed %, fast / slow</th>
<th>m to 1 % after first motion [s]</th></tr>
{''.join(rows)}
</table>
<h2>Efficiency against the Cramer-Rao bound</h2>
{eff_html}
<h2>The slow band against its bound</h2>
{bound_html}
<h2>Outside references on the same data</h2>
{ref_html}
{mujoco}
<h2>Figures</h2>
{imgs}
<p>All numbers are in <code>study.json</code>. Findings: <code>docs/estimation.md</code>.</p>
</body></html>
"""
    path = out_dir / "report.html"
    path.write_text(doc, encoding="utf-8")
    return path
