"""The metrics of docs/design.md ("Metrics"), defined once.

- :func:`mean_tracking_error`: the thesis's ``mean|F_ref - F_est| / RMS(F_ref) * 100 %``.
- :func:`variation_error`: ``RMS(F_ref - F_est) / RMS(F_ref - mean F_ref) * 100 %``, the error
  against the force's variation over the window (a constant at the window's mean scores 100 %).
- :func:`variation_explained`: ``(1 - var(F_ref - F_est) / var(F_ref)) * 100 %``, the share of
  the force's variation that the estimate follows (a constant scores 0 %, a worse one less).
- :func:`relative_error_percentiles`: pointwise ``|F_ref - F_est| / |F_ref|``, as percentiles
  (the maximum explodes at zero crossings, so it is not reported).
- :func:`convergence_time`: the first time after which a parameter stays within a band of a
  reference value.
- :func:`parameter_error`: relative error against truth over a window.
- :func:`amplitude_spectrum`: one-sided amplitude spectrum with a Hann window.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray


def window_mask(t: NDArray[np.float64], start: float, end: float) -> NDArray[np.bool_]:
    """Samples with ``start <= t < end``."""
    return (t >= start) & (t < end)


def mean_tracking_error(ref: NDArray[np.float64], est: NDArray[np.float64]) -> float:
    """``mean|ref - est| / RMS(ref)`` in percent (the thesis's figure of merit)."""
    ref = np.asarray(ref, dtype=float)
    est = np.asarray(est, dtype=float)
    ok = np.isfinite(ref) & np.isfinite(est)
    if not ok.any():
        return float("nan")
    rms = float(np.sqrt(np.mean(ref[ok] ** 2)))
    if rms == 0.0:
        return float("nan")
    return float(100.0 * np.mean(np.abs(ref[ok] - est[ok])) / rms)


def _finite_pair(ref: NDArray[np.float64], est: NDArray[np.float64]) -> tuple[
        NDArray[np.float64], NDArray[np.float64]]:
    ref = np.asarray(ref, dtype=float)
    est = np.asarray(est, dtype=float)
    ok = np.isfinite(ref) & np.isfinite(est)
    return ref[ok], est[ok]


def variation_error(ref: NDArray[np.float64], est: NDArray[np.float64]) -> float:
    """``RMS(ref - est) / RMS(ref - mean(ref))`` in percent: the error as a share of the
    reference's variation about its mean. The thesis's measure divides by ``RMS(ref)`` instead,
    which for a grip force of 13 N that varies by 0.1 N is almost all constant."""
    r, e = _finite_pair(ref, est)
    if r.size < 2:
        return float("nan")
    spread = float(np.sqrt(np.mean((r - r.mean()) ** 2)))
    if spread == 0.0:
        return float("nan")
    return float(100.0 * np.sqrt(np.mean((r - e) ** 2)) / spread)


def variation_explained(ref: NDArray[np.float64], est: NDArray[np.float64]) -> float:
    """``1 - var(ref - est) / var(ref)`` in percent: how much of the reference's variation the
    estimate follows, a constant offset forgiven (that is in :func:`variation_error`)."""
    r, e = _finite_pair(ref, est)
    if r.size < 2:
        return float("nan")
    v = float(np.var(r))
    if v == 0.0:
        return float("nan")
    return float(100.0 * (1.0 - np.var(r - e) / v))


def relative_error_percentiles(
    ref: NDArray[np.float64],
    est: NDArray[np.float64],
    percentiles: tuple[float, ...] = (50.0, 90.0, 99.0),
) -> dict[str, float]:
    """Percentiles of ``|ref - est| / |ref|`` in percent, over samples with ``ref != 0``."""
    ref = np.asarray(ref, dtype=float)
    est = np.asarray(est, dtype=float)
    ok = np.isfinite(ref) & np.isfinite(est) & (ref != 0.0)
    if not ok.any():
        return {f"p{p:g}": float("nan") for p in percentiles}
    rel = 100.0 * np.abs(ref[ok] - est[ok]) / np.abs(ref[ok])
    return {f"p{p:g}": float(np.percentile(rel, p)) for p in percentiles}


def convergence_time(
    t: NDArray[np.float64],
    value: NDArray[np.float64],
    reference: float,
    band: float = 0.05,
    t_start: float = 0.0,
) -> float:
    """First time, measured from ``t_start``, after which ``value`` stays within
    ``reference * (1 +- band)`` to the end of the record. NaN if it never does."""
    t = np.asarray(t, dtype=float)
    value = np.asarray(value, dtype=float)
    sel = t >= t_start
    tt, vv = t[sel], value[sel]
    if tt.size == 0:
        return float("nan")
    outside = ~(np.abs(vv - reference) <= band * abs(reference))
    if not outside.any():
        return 0.0
    last = int(np.nonzero(outside)[0][-1])
    if last == tt.size - 1:
        return float("nan")
    return float(tt[last + 1] - t_start)


def parameter_error(
    value: NDArray[np.float64], truth: float
) -> dict[str, float]:
    """Relative error [%] of a parameter track against the truth: at the end, mean, worst."""
    v = np.asarray(value, dtype=float)
    v = v[np.isfinite(v)]
    if v.size == 0 or truth == 0.0 or not np.isfinite(truth):
        return {"final": float("nan"), "mean_abs": float("nan"), "max_abs": float("nan")}
    with np.errstate(over="ignore", invalid="ignore"):  # a wound-up estimate may be inf
        rel = 100.0 * (v - truth) / abs(truth)
    return {"final": float(rel[-1]), "mean_abs": float(np.mean(np.abs(rel))),
            "max_abs": float(np.max(np.abs(rel)))}


def drift(value: NDArray[np.float64]) -> float:
    """Peak-to-peak excursion of a parameter track, relative to its median, in percent."""
    v = np.asarray(value, dtype=float)
    v = v[np.isfinite(v)]
    if v.size == 0:
        return float("nan")
    med = float(np.median(v))
    if med == 0.0:
        return float("nan")
    with np.errstate(over="ignore", invalid="ignore"):
        return float(100.0 * (v.max() - v.min()) / abs(med))


def amplitude_spectrum(
    x: NDArray[np.float64], dt: float, detrend: bool = True
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """One-sided amplitude spectrum of ``x`` sampled every ``dt`` [s], Hann-windowed.

    Returns ``(f [Hz], |X| [unit of x])``, scaled so that a sinusoid of amplitude ``A`` at a bin
    frequency shows as ``A``.
    """
    x = np.asarray(x, dtype=float)
    x = np.where(np.isfinite(x), x, 0.0)
    if detrend:
        x = x - x.mean()
    win = np.hanning(x.size)
    X = np.fft.rfft(x * win)
    f = np.asarray(np.fft.rfftfreq(x.size, dt), dtype=np.float64)
    amp: NDArray[np.float64] = 2.0 * np.abs(X) / win.sum()
    return f, amp
