"""What the operator felt: the forces the operator side rendered against the forces the robot
measured, and how long it rendered nothing or a stale model.

MMT is judged at the operator's hand. Per analysis window, with the device's forces taken back to
the robot's scale (``grip_force_scale``, ``hand_force_scale``)::

    F_felt(t)   = grip_force_scale * F_finger_render(t)            [N]   robot finger force felt
    f_felt_x(t) = -hand_force_scale * f_hand_x_render(t)           [N]   wrist load felt (x)
    followed    = 1 - var(F_meas(t) - F_felt(t + lag)) / var(F_meas)      [%]

``F_meas`` is the finger-force sensor's own reading (``F1_meas``; the robust estimators' filtered
``F1_filt`` has the object's shift taken out, and the operator should feel the shift) and the
filtered wrist force ``f_wrist_x_filt``; the sensor's noise caps the finger's share below 100 %. The
operator side renders from its own device state, so its force leads the robot's measurement by
about the forward delay; ``lag`` [s] is the shift in ``[-max_lag, max_lag]`` that follows most,
reported beside the figure at zero lag.

With the shift load rendered (``operator_side.render_shift``, :func:`mmtele.operator.render.
shift_load`), ``contact_only_followed_at_lag_pct`` is the same share for the contact model alone:
the rendered force less the recorded ``fade * (-m_y_rx a_y / 2)`` where a force was rendered
(the device's clamp, which would cut both, is not undone).

Over the whole run: the share of the ticks the robot held the object with no finger force
rendered (``finger_zero_fraction``) and the time [s] of the last such tick (``finger_zero_last_s``:
a run whose only ones are its first, before the first packet, never left the operator without a
finger force after them); the share of the run faded below full gain (``faded_fraction``) and with
parameters older than the link timeout (``stale_fraction``).

``noise_ceiling_pct`` per finger window: the most a perfect rendering can follow of the sensor's
reading, ``1 - sigma^2 / var(F_meas)`` with ``sigma`` the finger sensor's declared noise.

A record without the operator side's columns (a replay, a robot side's own record) gives
``{"operator_side_recorded": false}`` and nothing else: what an operator felt is not known.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from mmtele.analysis.metrics import variation_explained
from mmtele.analysis.source import RecordSource
from mmtele.scenario import Scenario

MAX_LAG_S = 2.0
"""The longest lead or lag [s] searched between the rendered and the measured force; a run
searches no further than its round trip and 200 ms."""

HELD_N = 0.5
"""A measured finger force [N] above which the robot holds the object (for the zero share)."""

ZERO_N = 1e-6
"""A rendered device force [N] at or below which the operator feels nothing."""


def best_lag(ref: NDArray[np.float64], felt: NDArray[np.float64], dt: float,
             max_lag_s: float = MAX_LAG_S) -> tuple[float, float]:
    """``(lag [s], followed [%])``: the shift of ``felt`` against ``ref`` that follows the most
    of ``ref``'s variation, searched on a 10 ms grid (positive: ``felt`` leads)."""
    step = max(1, round(0.01 / dt))
    n_max = min(int(max_lag_s / dt), ref.size // 4)
    best = (0.0, variation_explained(ref, felt))
    for k in range(-n_max, n_max + 1, step):
        if k == 0:
            continue
        r, f = (ref[:-k], felt[k:]) if k > 0 else (ref[-k:], felt[:k])
        v = variation_explained(r, f)
        if np.isfinite(v) and (not np.isfinite(best[1]) or v > best[1]):
            best = (-k * dt, v)  # k < 0 pairs felt(t) with ref(t + |k| dt): felt leads
    return best


def _mean(x: NDArray[np.float64]) -> float:
    """Mean of the finite values [N]; NaN for none."""
    x = x[np.isfinite(x)]
    return float(x.mean()) if x.size else float("nan")


def _spreads(ref: NDArray[np.float64], felt: NDArray[np.float64]) -> dict[str, float]:
    """The measured force's variation and the felt force's error, both as RMS about the mean
    [N]: the two terms of the share followed, for a reader who wants the forces."""
    ok = np.isfinite(ref) & np.isfinite(felt)
    if ok.sum() < 2:
        return {"variation_rms_N": float("nan"), "error_rms_N": float("nan")}
    return {"variation_rms_N": float(np.std(ref[ok])),
            "error_rms_N": float(np.std(ref[ok] - felt[ok]))}


def _window(src: RecordSource, a: float, b: float, names: tuple[str, ...]) -> dict[
        str, NDArray[np.float64]]:
    r0, r1 = src.rows_between(a, b)
    d = src.load(names, r0, r1)
    return {n: d[:, i] for i, n in enumerate(names)}


def felt_metrics(src: RecordSource, sc: Scenario) -> dict[str, Any]:
    """The ``felt`` block of ``metrics.json`` (see the module's docstring)."""
    ms = sc.operator_side
    rendered = False
    for blk in src.blocks(("F_finger_render",)):
        if np.isfinite(blk).any():
            rendered = True
            break
    if not rendered:  # a replay, or a robot side's own record: no operator side ran
        return {"operator_side_recorded": False}
    out: dict[str, Any] = {"operator_side_recorded": True, "finger": {}, "hand_x": {}}
    ch = sc.channel
    max_lag = min(MAX_LAG_S, ch.forward.delay + ch.backward.delay + 0.2)
    shift = ms.render_shift and ms.operator == "position" and ms.architecture == "mmt"
    out["shift_rendered"] = bool(shift)
    for w, (a, b) in sc.windows("flexible").items():
        c = _window(src, a, b, ("F1_meas", "F_finger_render", "m_y_rx", "a_hand_y_dev",
                                "fade_gain_render", "F1_true"))
        felt = ms.grip_force_scale * c["F_finger_render"]
        lag, best = best_lag(c["F1_meas"], felt, sc.dt, max_lag)
        out["finger"][w] = {"followed_pct": variation_explained(c["F1_meas"], felt),
                            **_spreads(c["F1_meas"], felt),
                            "followed_at_lag_pct": best, "lag_s": lag,
                            "mean_felt_N": _mean(felt), "mean_measured_N": _mean(c["F1_meas"])}
        sigma = sc.sensors.finger_force.noise
        v_meas = float(np.nanvar(c["F1_meas"])) if c["F1_meas"].size > 1 else float("nan")
        out["finger"][w]["noise_ceiling_pct"] = (100.0 * (1.0 - sigma**2 / v_meas)
                                                 if v_meas > 0.0 else float("nan"))
        if np.isfinite(c["F1_true"]).any():  # the simulator's force, without the sensor's noise
            out["finger"][w]["followed_vs_true_at_lag_pct"] = best_lag(c["F1_true"], felt, sc.dt,
                                                                       max_lag)[1]
        if shift:  # the contact model alone: the rendered force less its shift load
            load = -0.5 * c["m_y_rx"] * c["a_hand_y_dev"]  # render.shift_load
            contact = felt - np.where(felt > 0.0, c["fade_gain_render"] * load, 0.0)
            _, alone = best_lag(c["F1_meas"], contact, sc.dt, max_lag)
            out["finger"][w]["contact_only_followed_at_lag_pct"] = alone
    for w, (a, b) in sc.windows("inertial").items():
        c = _window(src, a, b, ("f_wrist_x_filt", "f_hand_x_render"))
        felt = -ms.hand_force_scale * c["f_hand_x_render"]
        lag, best = best_lag(c["f_wrist_x_filt"], felt, sc.dt, max_lag)
        out["hand_x"][w] = {"followed_pct": variation_explained(c["f_wrist_x_filt"], felt),
                            **_spreads(c["f_wrist_x_filt"], felt),
                            "followed_at_lag_pct": best, "lag_s": lag}
    timeout = sc.link_timeout
    n = held = zero = faded = stale = 0
    last_zero = float("nan")
    for blk in src.blocks(("F1_meas", "F_finger_render", "fade_gain_render", "param_age_rx",
                           "t")):
        n += blk.shape[0]
        hold = blk[:, 0] > HELD_N
        held += int(hold.sum())
        nothing = hold & (blk[:, 1] <= ZERO_N)  # a tick without the side's record is not one
        zero += int(np.sum(nothing))
        if nothing.any():
            last_zero = float(blk[np.nonzero(nothing)[0][-1], 4])
        faded += int(np.sum(blk[:, 2] < 1.0))
        age = blk[:, 3]
        stale += int(np.sum(~(age <= timeout)))  # no parameters yet counts as stale
    out["ticks"] = n
    out["held_ticks"] = held
    out["finger_zero_fraction"] = zero / held if held else float("nan")
    out["finger_zero_last_s"] = last_zero
    out["faded_fraction"] = faded / n if n else float("nan")
    out["stale_fraction"] = stale / n if n else float("nan")
    out["link_timeout_s"] = timeout
    return out


__all__ = ["HELD_N", "MAX_LAG_S", "ZERO_N", "best_lag", "felt_metrics"]
