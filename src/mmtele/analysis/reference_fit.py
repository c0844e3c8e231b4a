"""The Hunt-Crossley reference of a run whose object has no Hunt-Crossley parameters (a MuJoCo
flexcomp): a batch least-squares fit over the whole run, against which the estimators are
judged in place of a truth.

The fit is of the pad's true normal force against the true penetration and its rate::

    F1 = K x^n (1 + (B/K) xdot),   x = (w0 - w) / 2,   xdot = -wdot / 2

by nonlinear least squares (``scipy.optimize.least_squares``) in ``theta = [ln K, n, B/K]``,
from every :data:`STRIDE`-th tick in contact (``x > 0``, ``F1 > 0.1 N``), with ``w0`` the
object's width. Its residual says how far the flexcomp is from being a Hunt-Crossley contact at
all: a reference no estimator can beat. With a held grip the penetration hardly varies and the
fit is as unidentifiable as the estimators are; the fit reports its own parameters' standard
errors for that reason.

:func:`fit_reference_with_width` fits ``w0`` too, as the estimator with
``refine_width`` does: where the data determine the object's apparent width, that is it.

:class:`WithReference` serves a record with its ``K_true``, ``B_true`` and ``n_true`` columns
filled with the reference, so that every metric of :mod:`mmtele.analysis.summary` judges against
it unchanged.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import least_squares

from mmtele.analysis.source import RecordSource

STRIDE = 10
"""Every this many ticks enter the fit (the force is low-pass; neighbours add little)."""


def fit_reference(src: RecordSource, w0: float, dt: float,
                  window: tuple[float, float] | None = None,
                  forgetting: float | None = None) -> dict[str, Any]:
    """The reference ``{K, B, n}``, their standard errors, the residual's RMS [N] and the share
    of the force's variation the fit follows, from the record's ``F1_true`` and ``w_true``
    over the whole run, or over ``window`` [s] (a squeeze: where the data determine it).

    With ``forgetting`` (``lam`` per tick of ``dt``) each sample weighs ``lam^k``, ``k`` its
    ticks before the window's end: the estimator's own exponential window, so that the fit is
    the best any estimator with that memory can reach at that time, the yardstick for a contact
    that changes during the run (the residual's figures stay unweighted)."""
    F_parts, w_parts = [], []
    r0, r1 = src.rows_between(*window) if window is not None else (0, src.n_rows)
    for blk in src.blocks(("F1_true", "w_true"), r0, r1):
        F_parts.append(blk[:, 0])
        w_parts.append(blk[:, 1])
    F_all = np.concatenate(F_parts) if F_parts else np.empty(0)
    w_all = np.concatenate(w_parts) if w_parts else np.empty(0)
    nan = float("nan")
    empty = {"K": nan, "B": nan, "n": nan, "K_se": nan, "B_se": nan, "n_se": nan,
             "rms_N": nan, "explained_pct": nan, "samples": 0}
    if F_all.size < 10:
        return empty
    xdot_all = -0.5 * np.gradient(w_all, dt)
    x = 0.5 * (w0 - w_all[::STRIDE])
    xdot = xdot_all[::STRIDE]
    F = F_all[::STRIDE]
    ok = np.isfinite(x) & np.isfinite(F) & np.isfinite(xdot) & (x > 1e-5) & (F > 0.1)
    ticks_before_end = (F_all.size - 1 - np.arange(F_all.size)[::STRIDE])[ok]
    x, xdot, F = x[ok], xdot[ok], F[ok]
    if F.size < 10:
        return empty
    sw = (np.sqrt(forgetting ** ticks_before_end) if forgetting is not None
          else np.ones(F.size))  # the square roots of the weights

    def model(th: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.exp(th[0]) * x ** th[1] * (1.0 + th[2] * xdot)

    # a start from the log-linear fit of the static part, ln F = ln K + n ln x
    A = np.column_stack([np.ones(F.size), np.log(x)])
    lnK, n0 = np.linalg.lstsq(A * sw[:, None], np.log(F) * sw, rcond=None)[0]
    res = least_squares(lambda th: sw * (model(th) - F), x0=[lnK, n0, 0.0], method="lm")
    th = res.x
    resid = model(th) - F
    dof = max(1.0, float(np.sum(sw**2) ** 2 / np.sum(sw**4)) - 3.0)  # the effective samples
    try:
        cov = np.linalg.inv(res.jac.T @ res.jac) * float(res.fun @ res.fun) / dof
        se = np.sqrt(np.maximum(np.diag(cov), 0.0))
    except np.linalg.LinAlgError:
        se = np.full(3, np.inf)
    K = float(np.exp(th[0]))
    var = float(np.var(F))
    return {"K": K, "B": float(th[2] * K), "n": float(th[1]),
            "K_se": float(K * se[0]), "B_se": float(abs(K) * se[2]), "n_se": float(se[1]),
            "rms_N": float(np.sqrt(np.mean(resid**2))),
            "explained_pct": float(100.0 * (1.0 - np.var(resid) / var)) if var > 0 else nan,
            "samples": int(F.size)}


def fit_reference_with_width(src: RecordSource, w0_guess: float, dt: float,
                             window: tuple[float, float] | None = None) -> dict[str, Any]:
    """As :func:`fit_reference` with the width ``w0`` fitted too, from ``w0_guess`` [m]:
    ``{K, B, n, w0}`` with their standard errors and the RMS residual [N]."""
    r0, r1 = src.rows_between(*window) if window is not None else (0, src.n_rows)
    parts = [blk for blk in src.blocks(("F1_true", "w_true"), r0, r1)]
    nan = float("nan")
    out = {p: nan for p in ("K", "B", "n", "w0", "K_se", "B_se", "n_se", "w0_se", "rms_N")}
    if not parts:
        return out
    data = np.concatenate(parts)
    F_all, w_all = data[:, 0], data[:, 1]
    xdot = (-0.5 * np.gradient(w_all, dt))[::STRIDE]
    F, w = F_all[::STRIDE], w_all[::STRIDE]
    ok = np.isfinite(F) & np.isfinite(w) & np.isfinite(xdot) & (F > 0.1)
    F, w, xdot = F[ok], w[ok], xdot[ok]
    start = fit_reference(src, w0_guess, dt, window)
    if F.size < 10 or not np.isfinite(start["K"]):
        return out

    def resid(th: NDArray[np.float64]) -> NDArray[np.float64]:
        x = np.maximum(0.5 * (th[3] - w), 1e-9)
        return np.exp(th[0]) * x ** th[1] * (1.0 + th[2] * xdot) - F

    th0 = [np.log(start["K"]), start["n"], start["B"] / start["K"], w0_guess]
    # a window that determines no width (a held grip) sends the search where x^n overflows:
    # its answer is then judged by its standard errors, not announced on the console
    with np.errstate(over="ignore", invalid="ignore"):
        res = least_squares(resid, x0=th0, method="lm")
    th = res.x
    try:
        cov = np.linalg.inv(res.jac.T @ res.jac) * float(res.fun @ res.fun) / max(1, F.size - 4)
        se = np.sqrt(np.maximum(np.diag(cov), 0.0))
    except np.linalg.LinAlgError:
        se = np.full(4, np.inf)
    K = float(np.exp(th[0]))
    return {"K": K, "B": float(th[2] * K), "n": float(th[1]), "w0": float(th[3]),
            "K_se": float(K * se[0]), "B_se": float(abs(K) * se[2]), "n_se": float(se[1]),
            "w0_se": float(se[3]), "rms_N": float(np.sqrt(np.mean(res.fun ** 2)))}


SPAN = 10.0
"""The length [s] of each window of the reference's track (:func:`fit_reference_track`): twice
the robust estimators' default memory (forgetting 0.9998 at 1 kHz, 5 s)."""
WELL_FITTED = 0.05
"""A window's fit is a reference only where its ``K`` is determined to this relative standard
error: a held grip's window fits any point of the ridge ``ln K + n ln x``."""


def fit_reference_track(src: RecordSource, w0: float, dt: float,
                        span: float = SPAN) -> list[dict[str, Any]]:
    """The reference fitted window by window, consecutive windows of ``span`` [s] ending at the
    record's end (the first, if shorter than half a span, joins the next): a contact that
    changes during the run (a flexcomp block creeping along the pads, its grasp shifting in a
    carry) has one reference per window, not one over the run. Each entry is
    :func:`fit_reference`'s with its ``window`` [s] and ``rows`` and whether it is
    ``determined`` (:data:`WELL_FITTED`)."""
    if src.n_rows == 0:
        return []
    t_first, t_last = float(src.load(["t"], 0, 1)[0, 0]), float(src.last(["t"])[0])
    edges = [t_last + dt]
    while edges[-1] - span > t_first + 0.5 * span:
        edges.append(edges[-1] - span)
    edges.append(t_first)
    edges.reverse()
    out = []
    for a, b in zip(edges[:-1], edges[1:], strict=True):
        r = fit_reference(src, w0, dt, (a, b))
        rel = r["K_se"] / r["K"] if np.isfinite(r["K"]) and r["K"] > 0 else math.inf
        out.append({**r, "window": [a, b], "rows": list(src.rows_between(a, b)),
                    "determined": bool(rel <= WELL_FITTED)})
    return out


class WithReference(RecordSource):
    """``src`` with its ``K_true``, ``B_true``, ``n_true`` columns read as the reference: the
    constants of ``ref``, or where a ``track`` is given, each row its own window's fit (NaN in a
    window the fit does not determine, so that no metric judges an estimate against it)."""

    def __init__(self, src: RecordSource, ref: dict[str, Any],
                 track: list[dict[str, Any]] | None = None) -> None:
        self.src = src
        self.columns = src.columns
        self.n_rows = src.n_rows
        self.const = {f"{p}_true": float(ref[p]) for p in ("K", "B", "n")}
        self.track = track or []

    def blocks(self, names: list[str] | tuple[str, ...], start: int = 0,
               stop: int | None = None) -> Iterator[NDArray[np.float64]]:
        names = list(names)
        row = start
        for blk in self.src.blocks(names, start, stop):
            rows = np.arange(row, row + blk.shape[0])
            row += blk.shape[0]
            for i, n in enumerate(names):
                if n not in self.const:
                    continue
                blk[:, i] = self.const[n]
                for w in self.track:
                    r0, r1 = w["rows"]
                    inside = (rows >= r0) & (rows < r1)
                    if inside.any():
                        blk[inside, i] = w[n[:-5]] if w["determined"] else math.nan
            yield blk


__all__ = ["SPAN", "STRIDE", "WELL_FITTED", "WithReference", "fit_reference",
           "fit_reference_track"]
