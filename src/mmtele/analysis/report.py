"""A run's report: the thesis's kinds of figure as PNG, and ``report.html`` that shows them.

Figures (each named as in the report):

- ``inertial_force_{x,y,z}.png``: measured against estimated wrist force per axis, whole run,
  with a magnified view of each analysis window (the thesis's Figures 8 and E.2-E.4);
- ``flexible_force.png``: measured against estimated finger force (Figure E.8);
- ``parameters.png``: the evolution of ``m`` per axis and of ``K``, ``B``, ``n``, with the truth
  (Figures E.7 and E.11-E.13);
- ``spectra.png``: log-log amplitude spectra of the estimation error and of the measured force,
  for the inertial x axis and the flexible model (Figures E.5, E.6, E.9, E.10);
- ``rendered.png``: the forces the operator side renders on the device, with its limits;
- ``beside.png``, for a run with estimators beside (``estimation.beside``): both sets' mass,
  ``K`` and ``n``, and their wrist force in the slow band (:mod:`mmtele.analysis.beside_report`).
"""

from __future__ import annotations

import functools
import html
import math
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.ticker import FixedLocator, NullLocator  # noqa: E402
from numpy.typing import NDArray  # noqa: E402

from mmtele.analysis.checks_report import recording_section, validation_section  # noqa: E402
from mmtele.analysis.live import live_section  # noqa: E402
from mmtele.analysis.metrics import amplitude_spectrum  # noqa: E402
from mmtele.analysis.model_report import model_section  # noqa: E402
from mmtele.analysis.plotting import (  # noqa: E402
    C_EST,
    C_MEAS,
    C_TRUE,
    DPI,
    finish_grid,
    overview,
    save_png,
    trace,
    zoom,
)
from mmtele.analysis.source import ArraySource, RecordSource  # noqa: E402
from mmtele.analysis.style import CSS  # noqa: E402
from mmtele.analysis.summary import Record  # noqa: E402
from mmtele.backends.registry import robot_kind  # noqa: E402
from mmtele.scenario import Scenario  # noqa: E402


def _fit_to_variation(ax: Any, t: NDArray[np.float64], *series: NDArray[np.float64]) -> None:
    """Limits that show the forces' variation, robustly: after the run's first second (a
    filter's or an estimator's start from zero), the estimate's 0.5th to 99.5th percentile
    joined with the measured force's 5th to 95th, when the whole range is more than twice that.
    A spike (a MuJoCo contact's 6e8 N) or a measured chatter of +-3 N then no longer hides an
    estimate's +-0.2 N; the share of the samples beyond the axis is written in the corner. Any
    further ``series`` (the truth, on MuJoCo the pad's unfiltered chatter) count for that share,
    not for the limits."""
    if t.size == 0:  # a window past the end of an incomplete run
        return
    late = t > t[0] + 1.0
    parts = []
    for v, (qlo, qhi) in zip(series[:2], ((5.0, 95.0), (0.5, 99.5)), strict=False):
        ok = np.isfinite(v) & late
        if ok.any():
            parts.append(np.percentile(v[ok], [qlo, qhi]))
    if not parts:
        return
    lo = float(min(p[0] for p in parts))
    hi = float(max(p[1] for p in parts))
    allv = np.concatenate(series)
    fin = allv[np.isfinite(allv)]
    if fin.size == 0:
        return
    span = hi - lo
    if span > 0.0 and float(fin.max() - fin.min()) > 2.0 * span:
        ylo, yhi = lo - 0.15 * span, hi + 0.15 * span
        ax.set_ylim(ylo, yhi)
        out = float(np.mean((fin < ylo) | (fin > yhi)))
        top = float(np.abs(fin).max())
        ax.text(0.01, 0.02, f"axis fitted: {100 * out:.2g} % of samples beyond it "
                f"(max |F| {top:.3g} N)", transform=ax.transAxes, fontsize=6.5, color="0.3",
                bbox={"facecolor": "white", "alpha": 0.7, "edgecolor": "none", "pad": 1})


def _force_figure(
    path: Path, t: NDArray[np.float64], meas: NDArray[np.float64], est: NDArray[np.float64],
    windows: dict[str, tuple[float, float]], views: dict[str, tuple[float, float]], title: str,
    ylabel: str, zoom: dict[str, Record], names: tuple[str, str, str], binned: bool,
) -> None:
    fig = plt.figure(figsize=(11, 6.2), dpi=DPI)
    grid = fig.add_gridspec(2, max(1, len(windows)), height_ratios=[1.1, 1.0])
    ax = fig.add_subplot(grid[0, :])
    trace(ax, t, meas, binned, color=C_MEAS, lw=0.8, label="measured (filtered)")
    trace(ax, t, est, binned, color=C_EST, lw=0.8, alpha=0.85, label="estimated")
    _fit_to_variation(ax, t, meas, est)
    for name, (a, b) in windows.items():
        ax.axvspan(a, b, color="0.9", zorder=0)
        ax.text(0.5 * (a + b), 1.0, name, transform=ax.get_xaxis_transform(), ha="center",
                va="bottom", fontsize=8)
    ax.set_title(title, pad=14)
    ax.set_xlabel("t [s]")
    ax.set_ylabel(ylabel)
    ax.legend(loc="upper right", fontsize=8)
    ax.grid(alpha=0.3)
    for i, name in enumerate(windows):
        a, b = views[name]
        z = zoom[name]
        sub = fig.add_subplot(grid[1, i])
        sub.plot(z("t"), z(names[0]), color=C_MEAS, lw=0.9, label="measured (filtered)")
        sub.plot(z("t"), z(names[1]), color=C_EST, lw=0.9, label="estimated")
        sub.plot(z("t"), z(names[2]), color=C_TRUE, lw=0.6, ls="--", label="true", alpha=0.5,
                 zorder=1)
        _fit_to_variation(sub, z("t"), z(names[0]), z(names[1]), z(names[2]))
        band = f"{name} band" if name in ("fast", "slow") else f"window {name}"
        sub.set_title(f"{band}, t = {a:g}-{b:g} s", fontsize=9)
        sub.set_xlabel("t [s]")
        sub.set_ylabel(ylabel)
        sub.grid(alpha=0.3)
        if i == 0:
            sub.legend(fontsize=7, loc="upper right")
    fig.tight_layout()
    save_png(fig, path)
    plt.close(fig)


def _symlog_ticks(v: NDArray[np.float64], linthresh: float) -> list[float]:
    """0 and at most four decades each side, none inside the linear band around zero (where
    the labels either side of zero would overlap)."""
    finite = v[np.isfinite(v)]  # an estimate that ran to infinity is off the axis, not on it
    top = float(np.max(np.abs(finite), initial=0.0))
    lo = math.ceil(math.log10(linthresh)) + 1
    hi = max(lo, math.floor(math.log10(top)) if top > 0 else lo)
    step = max(1, math.ceil((hi - lo + 1) / 4))
    decades = [10.0**k for k in range(lo, hi + 1, step)]
    return sorted([0.0, *decades, *(-d for d in decades)])


def _parameters_figure(path: Path, c: Record, sc: Scenario,
                       truth: dict[str, float] | None = None) -> None:
    t = c("t")
    obj = sc.object
    tv = {"K": obj.contact.K, "B": obj.contact.B, "n": obj.contact.n}
    for p in tv:  # a run's own truth or reference (MuJoCo's fit) over the scenario's
        if truth is not None and np.isfinite(truth.get(p, np.nan)):
            tv[p] = float(truth[p])
    fig, axes = plt.subplots(2, 2, figsize=(11, 6.5), dpi=DPI)
    ax = axes[0, 0]
    # the truth drawn first and faint, so that an estimate on it (m (z) mostly) stays visible
    ax.axhline(obj.mass, color="0.55", ls="--", lw=0.8, label="truth", zorder=1)
    for axis, color, w in zip("xyz", ("#1f77b4", "#2ca02c", "#9467bd"), (0.8, 0.8, 1.4),
                              strict=True):
        trace(ax, t, c(f"m_{axis}_hat"), c.binned, lw=w, color=color, label=f"m ({axis})",
               zorder=3 if axis == "z" else 2)
    ax.set_ylim(-0.5 * obj.mass, 2.5 * obj.mass)
    ax.set_ylabel("m [kg]")
    ax.legend(fontsize=7, ncol=2)
    ax.set_title("inertial: mass per axis")
    fx = sc.estimation.flexible
    specs = [("K_hat", tv["K"], "K [N/m^n]", "log", fx.K0),
             ("B_hat", tv["B"], "B [N s/m^(n+1)]", "symlog", fx.B0),
             ("n_hat", tv["n"], "n [-]", "linear", fx.n0)]
    for ax, (name, true_value, label, scale, guess) in zip(
            (axes[0, 1], axes[1, 0], axes[1, 1]), specs, strict=True):
        # the initial guess, before the first sample: the thesis's K0 = 50 predicts 0.03 N at
        # 3 mm where 13 N is measured, so its first update moves n from 1.3 to about 0.26
        ax.plot([t[0]], [guess], marker="o", ms=5, mfc="none", color="k", ls="none",
                label="initial guess", zorder=5)
        v = c(name)
        if scale == "log":
            v = np.where(v > 0, v, np.nan)
            ax.set_yscale("log")
        elif scale == "symlog":
            lt = max(abs(true_value) * 1e-3, 1e-6)
            ax.set_yscale("symlog", linthresh=lt, linscale=1.5)
            ax.yaxis.set_major_locator(FixedLocator(_symlog_ticks(v, lt)))
            ax.yaxis.set_minor_locator(NullLocator())
        ax.axhline(true_value, color="0.55", ls="--", lw=0.8, label="truth", zorder=1)
        trace(ax, t, v, c.binned, lw=0.8, color=C_EST, label="estimate", zorder=2)
        ax.set_ylabel(label)
        ax.set_title(f"flexible: {label.split()[0]}")
        ax.legend(fontsize=7)
    if obj.contact.model == "hunt_crossley":
        axes[1, 1].set_ylim(-3.0, 5.0)
    finish_grid(fig, axes, path)


def _spectra_figure(path: Path, src: RecordSource, dt: float) -> None:
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2), dpi=DPI)
    pairs = [("inertial, x axis", "f_wrist_x_filt", "f_wrist_x_hat"),
             ("flexible", "F1_filt", "F1_hat")]
    for ax, (title, meas, est) in zip(axes, pairs, strict=True):
        f, A_m, A_e = _spectra(src, meas, est, dt)
        keep = (f > 0) & (f <= 50.0)
        ax.loglog(f[keep], A_m[keep], color=C_MEAS, lw=0.7, label="measured force")
        ax.loglog(f[keep], A_e[keep], color=C_EST, lw=0.7, alpha=0.85, label="estimation error")
        ax.set_xlabel("f [Hz]")
        ax.set_ylabel("amplitude [N]")
        ax.set_title(title)
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=8)
    fig.tight_layout()
    save_png(fig, path)
    plt.close(fig)


def _spectra(src: RecordSource, meas: str, est: str, dt: float) -> tuple[
        NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Amplitude spectra of the measured force and of the estimation error: over the whole run
    for a run of up to :data:`SPECTRUM_MAX` ticks, else the RMS over consecutive segments of
    that many (Welch's average, read a segment at a time)."""
    if src.n_rows <= SPECTRUM_MAX:
        d = src.load((meas, est))
        f, A_e = amplitude_spectrum(d[:, 0] - d[:, 1], dt)
        _, A_m = amplitude_spectrum(d[:, 0], dt)
        return f, A_m, A_e
    acc_m = acc_e = None
    n_seg = 0
    for a in range(0, src.n_rows - SPECTRUM_MAX + 1, SPECTRUM_MAX):
        d = src.load((meas, est), a, a + SPECTRUM_MAX)
        f, A_e = amplitude_spectrum(d[:, 0] - d[:, 1], dt)
        _, A_m = amplitude_spectrum(d[:, 0], dt)
        acc_m = A_m**2 if acc_m is None else acc_m + A_m**2
        acc_e = A_e**2 if acc_e is None else acc_e + A_e**2
        n_seg += 1
    assert acc_m is not None and acc_e is not None
    return f, np.sqrt(acc_m / n_seg), np.sqrt(acc_e / n_seg)


def _rendered_figure(path: Path, c: Record, sc: Scenario) -> None:
    t = c("t")
    fig, axes = plt.subplots(2, 1, figsize=(11, 5.0), dpi=DPI, sharex=True)
    trace(axes[0], t, c("F_finger_raw"), c.binned, color="0.6", lw=0.7, label="local model")
    trace(axes[0], t, c("F_finger_render"), c.binned, color=C_EST, lw=0.9,
           label="rendered (clamped)")
    axes[0].axhline(sc.operator_side.grip_force_limit, color="k", ls=":", lw=0.8,
                    label="device limit")
    axes[0].set_ylabel("gripper force [N]")
    axes[0].legend(fontsize=7, loc="upper right")
    for axis, color in zip("xyz", ("#1f77b4", "#2ca02c", "#9467bd"), strict=True):
        trace(axes[1], t, c(f"f_hand_{axis}_render"), c.binned, lw=0.8, color=color,
               label=f"hand {axis}")
    axes[1].set_ylabel("handle force [N]")
    axes[1].set_xlabel("t [s]")
    axes[1].legend(fontsize=7, ncol=3, loc="upper right")
    for ax in axes:
        ax.grid(alpha=0.3)
    axes[0].set_title("operator side: forces rendered on the device")
    fig.tight_layout()
    save_png(fig, path)
    plt.close(fig)


SPECTRUM_MAX = 1 << 18
"""The longest stretch (262 s at 1 kHz) whose spectrum is one FFT."""

def write_figures(run_dir: Path, record: NDArray[np.float64] | RecordSource,
                  columns: tuple[str, ...] | None, sc: Scenario,
                  beside: RecordSource | None = None,
                  truth: dict[str, float] | None = None) -> list[str]:
    """Draw every figure into ``run_dir``; returns their file names. ``record``: the record in
    memory, or a :class:`~mmtele.analysis.source.RecordSource` read a block at a time;
    ``beside``: the record of the estimators beside, if the run has them (``beside.png``)."""
    src = record if isinstance(record, RecordSource) else ArraySource(record, columns or ())
    names = []
    for ax in "xyz":
        name = f"inertial_force_{ax}.png"
        cols = (f"f_wrist_{ax}_filt", f"f_wrist_{ax}_hat", f"f_wrist_{ax}_true")
        c = overview(src, cols[:2])
        zoomed = {w: zoom(src, span, cols) for w, span in sc.views("inertial").items()}
        _force_figure(run_dir / name, c("t"), c(cols[0]), c(cols[1]), sc.windows("inertial"),
                      sc.views("inertial"),
                      f"inertial model: wrist force along {ax}", f"F_{ax} [N]", zoomed, cols,
                      c.binned)
        names.append(name)
    cols = ("F1_filt", "F1_hat", "F1_true")
    c = overview(src, cols[:2])
    zoomed = {w: zoom(src, span, cols) for w, span in sc.views("flexible").items()}
    _force_figure(run_dir / "flexible_force.png", c("t"), c(cols[0]), c(cols[1]),
                  sc.windows("flexible"), sc.views("flexible"), "flexible model: finger-1 force",
                  "F1 [N]", zoomed, cols, c.binned)
    names.append("flexible_force.png")
    _parameters_figure(run_dir / "parameters.png", overview(
        src, ("m_x_hat", "m_y_hat", "m_z_hat", "K_hat", "B_hat", "n_hat")), sc, truth)
    _spectra_figure(run_dir / "spectra.png", src, sc.dt)
    _rendered_figure(run_dir / "rendered.png", overview(
        src, ("F_finger_raw", "F_finger_render", "f_hand_x_render", "f_hand_y_render",
              "f_hand_z_render")), sc)
    names += ["parameters.png", "spectra.png", "rendered.png"]
    from mmtele.backends.mujoco_frames import FRAMES

    if robot_kind(sc).stills and (run_dir / FRAMES).is_file():
        names.insert(0, FRAMES)  # the run's stills
    from mmtele.analysis.model_report import FIGURE as MODEL_FIGURE
    from mmtele.analysis.model_report import model_figure

    if model_figure(run_dir / MODEL_FIGURE, src, max(sc.sensors.finger_force.noise, 1e-6)):
        names.insert(0, MODEL_FIGURE)
    if beside is not None and sc.beside() is not None:
        from mmtele.analysis.beside_report import FIGURE, beside_figure

        beside_figure(run_dir / FIGURE, src, beside, sc)
        names.insert(0, FIGURE)
    return names


def _fmt(v: Any, digits: int = 2, unit: str = "") -> str:
    if v is None or (isinstance(v, float) and not np.isfinite(v)):
        return "not reached"
    if isinstance(v, float):
        return f"{v:.{digits}f}{unit}"
    return html.escape(str(v))


def _title(sc: Scenario, metrics: dict[str, Any]) -> str:
    """What ran: a scenario, a replay of a recording, or a live run."""
    if "replay" in metrics:
        r = metrics["replay"]
        return f"replay of {Path(str(r['source'])).name} ({r['kind']}), scenario {sc.name}"
    if "live" in metrics:
        return f"live run, scenario {sc.name}"
    return sc.name


def _reference_note(metrics: dict[str, Any]) -> str:
    """For an object without Hunt-Crossley parameters (MuJoCo's flexcomp): what "truth" is."""
    r = metrics.get("reference")
    if not r:
        return ""
    which = ("fitted window by window; a "
             if r.get("track") else "a ")
    return (f"<p>The object is a MuJoCo flexcomp, which has no Hunt-Crossley parameters: the "
            f"truth column is the run's reference, {which}{html.escape(str(r['kind']))} "
            f"gives K = {r['K']:.4g} &plusmn; {r['K_se']:.2g}, B = {r['B']:.4g} &plusmn; "
            f"{r['B_se']:.2g}, n = {r['n']:.4g} &plusmn; {r['n_se']:.2g} (it follows "
            f"{_cell(r['explained_pct'], 1, ' %')} of the pad force's variation, RMS residual "
            f"{r['rms_N']:.3f} N, from {r['samples']} samples).{_drift(r)}</p>")


def _drift(r: dict[str, Any]) -> str:
    """The reference's own movement over the run, from its windows' fits."""
    track = r.get("track") or []
    n = r.get("windows_determined", 0)
    if not track:
        return ""
    a, b = track[-1]["window"]
    span = f"{b - a:.0f} s"
    if n < 2:
        return (f" Fitted window by window ({span} each), {n} of {len(track)} windows "
                "determine K: the estimates are judged against the windows that do.")
    return (f" Fitted window by window ({span} each), the contact's own K ranged "
            f"{r['K_window_min']:.4g}-{r['K_window_max']:.4g} and n "
            f"{r['n_window_min']:.3g}-{r['n_window_max']:.3g} over the {n} windows that "
            f"determine them (of {len(track)}): the object's contact changed during the run, so "
            "each tick's estimate is judged against its own window's fit and the final one "
            "against the last window's.")


def _kind(sc: Scenario, metrics: dict[str, Any]) -> str:
    """What kind of run this is, in a few words, for the thesis section's note."""
    if "replay" in metrics:
        return "a replay of a recording"
    if "live" in metrics:
        return "a live run"
    if robot_kind(sc).truth != "exact":
        return f"a simulation on the {sc.robot.backend} backend"
    if not metrics.get("has_truth", True):
        return "a run without the simulator's truth"
    return "windows " + ", ".join(sc.windows("flexible"))


def _run_line(sc: Scenario, metrics: dict[str, Any], speed: str) -> str:
    """What ran, in one line: a simulation's seed and link, or a replay's length and tick."""
    if "replay" in metrics:
        return (f"{sc.duration:g} s of recording on the robot side's {1e3 * sc.dt:g} ms tick; "
                f"{speed}.")
    robot, kind = "", robot_kind(sc)
    if not kind.compiled:  # what stood in the simulated robot's place
        played = functools.reduce(getattr, kind.played.split("."), sc) if kind.played else None
        robot = (f", robot backend {kind.name}"
                 + (f" playing back {html.escape(str(played))}" if played else ""))
    return (f"Seed {sc.seed}, {sc.duration:g} s at {1.0 / sc.dt:g} Hz, one-way delays "
            f"{1e3 * sc.channel.forward.delay:g} ms / {1e3 * sc.channel.backward.delay:g} ms"
            f"{robot}; {speed}.")


def _cell(v: Any, digits: int, unit: str) -> str:
    """A figure for a table: a dash where there is none (no truth, no variation)."""
    if v is None or (isinstance(v, float) and not np.isfinite(v)):
        return "-"
    return f"{v:.{digits}f}{unit}"


def _paragraph(title: str, sentences: list[str]) -> str:
    if not sentences:
        return ""
    return f"<p><b>{html.escape(title)}.</b> " + html.escape(" ".join(sentences)) + "</p>"


def _explanation(sc: Scenario, metrics: dict[str, Any]) -> str:
    """What the figures show, each sentence from a finding of this run
    (:mod:`mmtele.analysis.prose`)."""
    from mmtele.analysis import prose

    _, grip = prose.grip(metrics)
    method = sc.estimation.flexible.method
    parts = [f"<p>Estimators: flexible <code>{html.escape(method)}</code>,"
             f" inertial <code>{html.escape(sc.estimation.inertial.method)}</code>.</p>",
             _paragraph("Inertial model", prose.follows(metrics, "inertial.x", "inertial (x)")
                        + prose.inertial(metrics)),
             _paragraph("Flexible model", ([grip] if grip else [])
                        + prose.follows(metrics, "flexible", "finger-force")
                        + prose.parameters(metrics)
                        + prose.held_grip_physics(metrics, method))]
    return "\n".join(p for p in parts if p)


def warnings_section(metrics: dict[str, Any]) -> str:
    """The run's warnings (:func:`mmtele.analysis.claims.run_warnings`), marked, at the top."""
    ws = metrics.get("warnings") or []
    if not ws:
        return ""
    items = "".join(f"<li><code>{html.escape(w['code'])}</code>: {html.escape(w['message'])}"
                    "</li>" for w in ws)
    return (f"<div class='warnings'><p><b>Warnings ({len(ws)})</b>, each from the metric it "
            f"names in <code>metrics.json</code> (<code>warnings</code>):</p><ul>{items}</ul>"
            "</div>")


def felt_section(sc: Scenario, metrics: dict[str, Any]) -> str:
    """What the operator felt (:mod:`mmtele.analysis.felt`): in words from its findings, and
    the figures per window."""
    from mmtele.analysis import prose
    from mmtele.analysis.meaningful import why_not

    fm = metrics.get("felt")
    if not fm:
        return ""
    if not fm.get("operator_side_recorded", True):
        return ("<h2>What the operator felt</h2><p>" + html.escape(" ".join(prose.felt(metrics)))
                + "</p>")
    rows = []
    for kind, sec in (("finger", fm.get("finger") or {}), ("hand (x)", fm.get("hand_x") or {})):
        for w, r in sec.items():
            cells = []
            for key in ("followed_pct", "followed_at_lag_pct"):
                reason = why_not(r, key)
                cells.append(f"<td title='{html.escape(reason)}'>not meaningful</td>" if reason
                             else _followed(r.get(key)))
            for key in ("followed_vs_true_at_lag_pct", "contact_only_followed_at_lag_pct"):
                cells.append(_followed(r.get(key)) if key in r else "<td>-</td>")
            rows.append(f"<tr><td>{kind}</td><td>{html.escape(w)}</td>{''.join(cells)}"
                        f"<td>{_cell(1e3 * r['lag_s'], 0, ' ms')}</td>"
                        f"<td>{_cell(r.get('variation_rms_N'), 3, ' N')}</td>"
                        f"<td>{_cell(r.get('error_rms_N'), 3, ' N')}</td></tr>")
    rd = metrics.get("rendered", {})
    c = metrics.get("counters", {})
    refused = c.get("params_refused")
    po_f, po_h = rd.get("po_finger_J") or {}, rd.get("po_hand_J") or {}
    refusal = (", ".join(f"{html.escape(k)}: {v}" for k, v in refused.items())
               if isinstance(refused, dict) and refused else "none")
    return f"""<h2>What the operator felt</h2>
<p>{html.escape(prose.front(metrics))} {html.escape(" ".join(prose.felt(metrics)))}</p>
<p>The forces the device rendered, taken back to the robot's scale, against the forces the robot
measured (the finger-force sensor's reading, the filtered wrist force), per window: the share of
the measured variation followed at zero lag and at the lead that follows most (the operator side
renders from its own device state, ahead of the robot by about the forward delay), the same
against the simulator's true force where the run has it, and, where the shift load is rendered
(<code>operator_side.render_shift</code>: the inertial model's <code>-m a_y / 2</code> from the
handle's acceleration, on top of the contact model), the contact model's share alone.</p>
<table><tr><th>force</th><th>window</th><th>followed, zero lag</th><th>followed, best lead</th>
<th>vs true, best lead</th><th>contact model alone</th>
<th>lead</th><th>measured variation (RMS)</th><th>error (RMS)</th></tr>
{"".join(rows)}
</table>
<table><tr><th>over the run</th><th>figure</th></tr>
<tr><td>no finger force rendered, share of the ticks the robot held the object</td>
<td>{_cell(_pct100(fm.get("finger_zero_fraction")), 1, " %")}</td></tr>
<tr><td>forces faded below full gain, share of the run</td>
<td>{_cell(_pct100(fm.get("faded_fraction")), 1, " %")}</td></tr>
<tr><td>parameters older than the link timeout ({_cell(fm.get("link_timeout_s"), 3, " s")}),
share of the run</td><td>{_cell(_pct100(fm.get("stale_fraction")), 1, " %")}</td></tr>
<tr><td>mean age of the parameters rendered</td>
<td>{_cell(rd.get("param_age_mean_s"), 2, " s")}</td></tr>
<tr><td>parameter packets refused, by reason</td><td>{refusal}</td></tr>
<tr><td>passivity observer's energy, finger: final / largest</td>
<td>{_cell(po_f.get("final"), 4, " J")} / {_cell(po_f.get("max"), 4, " J")}</td></tr>
<tr><td>passivity observer's energy, hand: final / largest</td>
<td>{_cell(po_h.get("final"), 4, " J")} / {_cell(po_h.get("max"), 4, " J")}</td></tr>
</table>"""


def _pct100(v: Any) -> Any:
    return 100.0 * v if isinstance(v, int | float) else v


def counters_table(counters: dict[str, Any]) -> str:
    """The run's counters as a table: one row a counter, a nested one flattened by its path,
    zero entries of a per-channel count left out."""
    rows: list[tuple[str, str]] = []

    def walk(prefix: str, v: Any) -> None:
        if isinstance(v, dict):
            for k, x in v.items():
                walk(f"{prefix}.{k}" if prefix else str(k), x)
        else:
            if prefix.count(".") >= 2 and v == 0:
                return
            rows.append((prefix, ", ".join(map(str, v)) if isinstance(v, list) else str(v)))

    walk("", counters)
    body = "".join(f"<tr><td><code>{html.escape(k)}</code></td><td>{html.escape(v)}</td></tr>"
                   for k, v in rows)
    return f"<table><tr><th>counter</th><th>value</th></tr>{body}</table>"


FOLLOWED_GOOD, FOLLOWED_BAD = 90.0, 50.0
"""The variation followed [%] from which a report marks an estimate good, and below which bad."""


def _followed(v: Any) -> str:
    """A cell of the variation followed, marked good or bad."""
    cls = ""
    if isinstance(v, int | float) and np.isfinite(v):
        cls = "good" if v >= FOLLOWED_GOOD else "bad" if v < FOLLOWED_BAD else ""
    return f"<td class='{cls}'>{_cell(v, 1, ' %')}</td>" if cls else f"<td>{_cell(v, 1, ' %')}</td>"


def _marked(res: dict[str, Any], key: str, cell: Any) -> str:
    """A table cell of ``res[key]``, or "not meaningful" with its reason as the cell's title."""
    from mmtele.analysis.meaningful import why_not

    reason = why_not(res, key)
    if reason:
        return f"<td class='nm' title='{html.escape(reason)}'>not meaningful</td>"
    return str(cell(res.get(key)))


def _plain(digits: int) -> Any:
    return lambda v: f"<td>{_cell(v, digits, ' %')}</td>"


def _variation_paragraph(metrics: dict[str, Any]) -> str:
    """The share of each force's variation that its estimate follows, per window."""
    rows = []
    for kind, sec in (("inertial, x", metrics["inertial"]["x"]),
                      ("flexible, finger 1", metrics["flexible"])):
        for w, res in sec.items():
            if not (isinstance(res, dict) and "variation_explained_vs_measured_pct" in res):
                continue
            rows.append(f"<tr><td>{kind}</td><td>{html.escape(w)}</td>"
                        f"{_marked(res, 'variation_explained_vs_measured_pct', _followed)}"
                        f"{_marked(res, 'variation_explained_vs_true_pct', _followed)}"
                        f"{_marked(res, 'variation_error_vs_measured_pct', _plain(1))}"
                        f"{_marked(res, 'mean_error_vs_measured_pct', _plain(2))}</tr>")
    return ("<p><code>1 - var(F - F_est) / "
            "var(F)</code> over each window: 100 % follows every change of the force, 0 % is no "
            "better than a constant at its mean, and less is worse. Beside it the error as a "
            "share of the variation, <code>RMS(F - F_est) / RMS(F - mean F)</code>, and the "
            "thesis's measure, which divides by <code>RMS F</code>. Marked "
            f"<span class='good'>good</span> from {FOLLOWED_GOOD:g} % and "
            f"<span class='bad'>bad</span> below {FOLLOWED_BAD:g} %.</p>"
            "<table><tr><th>force</th><th>window</th><th>variation followed, vs measured</th>"
            "<th>vs true</th><th>error / variation</th><th>thesis's measure</th></tr>"
            + "".join(rows) + "</table>")


def _thesis_and_parameter_rows(sc: Scenario, metrics: dict[str, Any]) -> tuple[str, str]:
    """The rows of the thesis-figures table and of the flexible-parameters table."""
    from mmtele.analysis.console import thesis_rows

    flex = metrics["flexible"]
    truth = bool(metrics.get("has_truth", True))
    table = "\n".join(
        f"<tr><td>{html.escape(name)}</td><td>{_fmt(th, 2, unit)}</td>"
        f"<td>{_fmt(ours, 2, unit)}</td>"
        + (f"<td>{_fmt(tr, 2, unit) if tr is not None else ''}</td>" if truth else "")
        + "</tr>" for name, th, ours, tr, unit in thesis_rows(metrics))

    def span(w: str, p: str) -> str:
        r = flex.get(w, {}).get(f"{p}_range")
        return "" if r is None else f"{r[0]:.3g} to {r[1]:.3g}"

    params = "\n".join(
        f"<tr><td>{p}</td><td>{_cell(tv if truth else None, 4, '')}</td>"
        f"<td>{flex[f'{p}_final']:.4g}</td>"
        f"<td>{_fmt(flex[f'{p}_convergence_s'], 2, ' s') if truth else '- (no truth)'}</td>"
        + "".join(f"<td>{span(w, p)}</td>" for w in sc.windows("flexible"))
        + "</tr>"
        for p, tv in ((p, metrics.get("truth_final", {}).get(p)) for p in ("K", "B", "n")))
    return table, params


def _thesis_section(metrics: dict[str, Any], sc: Scenario, table: str) -> str:
    """The section against the thesis's published figures, or why they do not apply."""
    truth = bool(metrics.get("has_truth", True))
    true_head = "<th>vs true</th>" if truth else ""
    where = ("in front" if metrics.get("thesis_set") == "front" else
             "beside mmtele's, over the same samples (recorded, not sent)")
    if "thesis" in metrics:
        thesis_section = f"""<h2>Against the thesis, by its own measure</h2>
<p>Mean tracking error, <code>mean|F_ref - F_est| / RMS(F_ref)</code>, over the scenario's
windows. "Measured" is the sensor signal after the robot side's filters, the force the estimator
fits and the thesis plotted; "true" is the simulator's force. For the grip force this measure
divides by 13 N that are almost all constant, so it says little of how well the estimate follows
the force (above).</p>
<p>The thesis's estimators ran {where} in this run; the figures are theirs.</p>
<table><tr><th>figure</th><th>thesis</th><th>its estimators here, vs measured</th>{true_head}
</tr>
{table}
</table>"""
    else:
        thesis_section = ("<h2>Against the thesis</h2><p>This run is not the thesis's "
                          "experiment (a simulation on mmtele's own plant, with its truth and "
                          "its fast and slow bands; this one: " + html.escape(_kind(sc, metrics))
                          + "), so the thesis's published figures do not apply to it and are "
                          "not shown.</p>")
    return thesis_section


def _incomplete_warning(metrics: dict[str, Any]) -> str:
    """A warning box for a run whose record or folder is incomplete; empty otherwise."""
    inc = metrics.get("incomplete")
    if inc:
        why = (f"{inc['ticks']} of {inc['of']} ticks were recorded; windows past the end show "
               "no figure" if inc["ticks"] < inc["of"] else
               "every tick was recorded, but the run folder's manifest says the run did not "
               "finish (it was cut short after its simulation, or its analysis failed)")
        return f"<div class='warnings'><p><b>Incomplete run:</b> {why}.</p></div>"
    return ""


def write_html(run_dir: Path, sc: Scenario, metrics: dict[str, Any], figures: list[str]) -> Path:
    """Write ``report.html`` with the summary table beside the thesis's figures."""
    table, params = _thesis_and_parameter_rows(sc, metrics)
    drift_heads = "".join(f"<th>range, {html.escape(w)}"
                          f"{' band' if w in ('fast', 'slow') else ''}</th>"
                          for w in sc.windows("flexible"))
    imgs = "\n".join(f'<figure><img src="{f}" alt="{f}"><figcaption>{f}</figcaption></figure>'
                     for f in figures)
    variation = _variation_paragraph(metrics)
    thesis_section = _thesis_section(metrics, sc, table)
    beside = ""
    if "beside" in metrics and sc.beside() is not None:
        from mmtele.analysis.beside_report import beside_section

        beside = beside_section(sc, metrics)
    recording = recording_section(metrics)
    frames = metrics.get("counters", {}).get("frames")
    if isinstance(frames, str) and frames.startswith("not rendered"):
        recording += f"<p class='note'>No pictures of the robot: {html.escape(frames)}.</p>"
    title = _title(sc, metrics)
    counters = counters_table(metrics.get("counters", {}))
    warning = warnings_section(metrics)
    rtf = metrics.get("real_time_factor")
    speed = (f"{rtf:.0f}&times; real time" if rtf else "recorded live by the two sides"
             if "live" in metrics else "analysed from the recording")
    warning_inc = _incomplete_warning(metrics)
    doc = f"""<!doctype html>
<html lang="en"><head><meta charset="utf-8">
<title>mmtele report: {html.escape(title)}</title>
<style>{CSS}</style></head><body>
<h1>mmtele report: {html.escape(title)}</h1>
<p class="note">The scenario, as written before the run: {html.escape(sc.description)}</p>
<p>{_run_line(sc, metrics, speed)}</p>
{warning_inc}{warning}
{recording}
{live_section(metrics)}
{felt_section(sc, metrics)}
<h2>The variation each estimate follows</h2>
{variation}
{beside}
{validation_section(metrics)}
{model_section(metrics)}
{thesis_section}
<h2>Flexible parameters</h2>
{_reference_note(metrics)}
<table><tr><th>parameter</th><th>truth</th><th>final estimate</th><th>convergence (&plusmn;5 %)</th>
{drift_heads}</tr>
{params}
</table>
<h2>What the figures show</h2>
{_explanation(sc, metrics)}
<h2>Figures</h2>
{imgs}
<h2>Counters</h2>
{counters}
<p>All metrics are in <code>metrics.json</code>; the full time series is in
<code>timeseries.parquet</code>; the resolved scenario is in <code>scenario.yaml</code>.</p>
</body></html>
"""
    path = run_dir / "report.html"
    tmp = path.with_name(".report.html.tmp")
    tmp.write_text(doc, encoding="utf-8")
    tmp.replace(path)
    return path
