"""Checks of the estimates that need no truth, for a recording from a rig as for a simulation.

**Out of sample.** The run is cut into stretches of :data:`STRETCH_S`. Each stretch's force is
predicted from the parameters the estimator held at the end of the stretch before (fitted
without it) and the regressors the robot side measured over it:

    F1_pred = K x^n + B x^n xdot          (Hunt-Crossley; k x + b xdot for Kelvin-Voigt)
    f_pred  = m a + b                      (the wrist force along x, where g has no part)

against the force each estimator fits (``F1_filt``, ``f_wrist_x_filt``). The figure is the
median over the stretches of the share of the force's variation the prediction follows
(:func:`~mmtele.analysis.metrics.variation_explained`). An estimate that has fitted the noise of
one stretch predicts the next badly; one that has found the object predicts it as well as it
fits.

**Whiteness.** What the estimate leaves over, ``F - F_est`` (``F_est`` is the a-priori
prediction, before the tick's update), is tested for remaining structure with the Ljung-Box
statistic over :data:`LAGS` lags, ``Q = n (n + 2) sum_k rho_k^2 / (n - k)``, against
chi-squared with ``LAGS`` degrees of freedom. The residual is low-pass filtered at the robot
side's cutoff, so it is first taken one sample per :data:`DECIMATE_CUTOFFS` cutoff periods
(40 ms for 10 Hz), where the filter leaves neighbouring samples nearly independent. A residual
that is not white holds force the model does not explain: with the grip held, the object's
shift.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.stats import chi2

from mmtele.analysis.metrics import variation_explained
from mmtele.analysis.source import RecordSource
from mmtele.models.contact import CONTACT_HUNT_CROSSLEY, CONTACT_KELVIN_VOIGT, contact_forces
from mmtele.scenario import Scenario

STRETCH_S = 5.0
"""Length [s] of the out-of-sample stretches."""
LAGS = 20
"""Lags of the Ljung-Box test."""
DECIMATE_CUTOFFS = 0.4
"""The residual's spacing for the whiteness test, in periods of the low-pass cutoff."""

_NAMES = ("t", "F1_filt", "F1_hat", "x_filt", "xdot_filt", "K_hat", "B_hat", "n_hat",
          "f_wrist_x_filt", "f_wrist_x_hat", "a_ee_x_filt", "m_x_hat", "b_wrist_x_hat")


def ljung_box(r: NDArray[np.float64], lags: int = LAGS) -> tuple[float, float]:
    """The Ljung-Box statistic of the series ``r`` and its p-value (NaN if too short)."""
    r = r[np.isfinite(r)]
    n = r.size
    if n <= 2 * lags:
        return float("nan"), float("nan")
    r = r - r.mean()
    denom = float(r @ r)
    if denom == 0.0:
        return float("nan"), float("nan")
    rho = np.array([float(r[k:] @ r[:-k]) / denom for k in range(1, lags + 1)])
    q = float(n * (n + 2) * np.sum(rho**2 / (n - np.arange(1, lags + 1))))
    return q, float(chi2.sf(q, lags))


def validate(src: RecordSource, sc: Scenario, t_start: float = 0.0) -> dict[str, Any]:
    """Out-of-sample prediction and whiteness of both estimates from ``t_start`` [s]."""
    model = (CONTACT_KELVIN_VOIGT if sc.estimation.flexible.method == "kelvin_voigt"
             else CONTACT_HUNT_CROSSLEY)
    per = max(1, int(round(STRETCH_S / sc.dt)))
    step = max(1, int(round(DECIMATE_CUTOFFS / sc.signals.cutoff / sc.dt)))
    at = {n: i for i, n in enumerate(_NAMES)}
    r0, _ = src.rows_between(t_start, np.inf)
    pred: dict[str, list[float]] = {"flexible": [], "inertial_x": []}
    resid: dict[str, list[NDArray[np.float64]]] = {"flexible": [], "inertial_x": []}
    held: NDArray[np.float64] | None = None  # the last row of the stretch before
    buf: list[NDArray[np.float64]] = []

    def stretch(s: NDArray[np.float64], before: NDArray[np.float64] | None) -> None:
        def c(name: str) -> NDArray[np.float64]:
            return s[:, at[name]]

        if before is not None:
            b = before
            F = contact_forces(model, c("x_filt"), c("xdot_filt"), b[at["K_hat"]],
                               b[at["B_hat"]], b[at["n_hat"]])
            pred["flexible"].append(variation_explained(c("F1_filt"), F))
            bias = b[at["b_wrist_x_hat"]]
            f = b[at["m_x_hat"]] * c("a_ee_x_filt") + (bias if np.isfinite(bias) else 0.0)
            pred["inertial_x"].append(variation_explained(c("f_wrist_x_filt"), f))
            # the residual past the first stretch, where the estimates start from their guess
            resid["flexible"].append((c("F1_filt") - c("F1_hat"))[::step])
            resid["inertial_x"].append((c("f_wrist_x_filt") - c("f_wrist_x_hat"))[::step])

    for blk in src.blocks(_NAMES, r0):
        buf.append(blk)
        have = sum(b.shape[0] for b in buf)
        if have < per:
            continue
        joined = np.vstack(buf)
        n_full = joined.shape[0] // per * per
        for a in range(0, n_full, per):
            s = joined[a:a + per]
            stretch(s, held)
            held = s[-1]
        buf = [joined[n_full:]] if joined.shape[0] > n_full else []
    out: dict[str, Any] = {"stretch_s": STRETCH_S, "lags": LAGS,
                           "residual_spacing_s": step * sc.dt}
    for kind in ("flexible", "inertial_x"):
        v = np.array([x for x in pred[kind] if np.isfinite(x)])
        q, p = ljung_box(np.concatenate(resid[kind]) if resid[kind] else np.empty(0))
        out[kind] = {
            "predicted_explained_median_pct": float(np.median(v)) if v.size else float("nan"),
            "predicted_explained_iqr_pct": ([float(np.percentile(v, 25)),
                                             float(np.percentile(v, 75))] if v.size
                                            else [float("nan")] * 2),
            "stretches": int(v.size),
            "ljung_box_q": q,
            "ljung_box_p": p,
            "residual_white_at_5pct": bool(p >= 0.05) if np.isfinite(p) else None,
        }
    return out


__all__ = ["DECIMATE_CUTOFFS", "LAGS", "STRETCH_S", "ljung_box", "validate"]
