"""Percentages whose denominator is at the noise or the error's level, marked "not meaningful".

A share such as ``1 - var(F - F_est) / var(F)`` or ``|F - F_est| / |F|`` is a ratio: where its
denominator is tiny (a force that hardly varies, a reference that crosses zero, a parameter whose
median is near zero) it reads −1e7 % and says nothing. :func:`guard` walks a run's metrics and,
for every figure named ``*_pct`` (or inside a mapping so named) whose magnitude exceeds
:data:`LIMIT_PCT`, replaces the figure with NaN (``null`` in ``metrics.json``) and records why in
the enclosing mapping's ``not_meaningful`` entry: ``{key: reason}``. Readers print the reason in
the figure's place.
"""

from __future__ import annotations

import math
from typing import Any

LIMIT_PCT = 1000.0
"""The magnitude [%] past which a percentage is not read as a result."""

NOT_MEANINGFUL = "not_meaningful"
"""The key under which a mapping lists its figures that are not meaningful, with the reason."""


def reason_for(key: str, section: dict[str, Any]) -> str:
    """Why the figure ``key`` of ``section`` is not meaningful, from what the key measures."""
    if key.startswith("relative_error"):
        return ("a pointwise |F - F_est| / |F| where the reference F crosses zero: its "
                "denominator is at the noise level")
    if "drift" in key:
        return "the parameter's peak-to-peak range is more than ten times its median"
    if key.endswith("_error_pct") and not key.startswith(("variation", "mean", "model")):
        return ("the estimate lay more than ten times its truth away from it: read the "
                "parameter's range instead")
    spread = section.get("variation_rms_N")
    err = section.get("error_rms_N")
    if isinstance(spread, float) and isinstance(err, float):
        return (f"the error ({err:.3g} N RMS) is more than three times the force's variation "
                f"({spread:.3g} N RMS), its denominator")
    return ("its denominator, the reference's variation, is at the error's or the noise's "
            "level (the error's variance is more than ten times it)")


def guard(metrics: dict[str, Any], path: str = "") -> list[dict[str, Any]]:
    """Mark, in place, every percentage of ``metrics`` beyond :data:`LIMIT_PCT`; returns one
    entry ``{metric, value, reason}`` per figure marked (``metric``: its dotted path)."""
    marked: list[dict[str, Any]] = []
    for key in list(metrics):
        v = metrics[key]
        here = f"{path}.{key}" if path else key
        if key == NOT_MEANINGFUL:
            continue
        if isinstance(v, dict):
            if key.endswith("_pct"):  # a mapping of percentiles or of final/mean/max
                for sub, x in list(v.items()):
                    if _beyond(x):
                        reason = reason_for(key, metrics)
                        v[sub] = float("nan")
                        v.setdefault(NOT_MEANINGFUL, {})[sub] = reason
                        marked.append({"metric": f"{here}.{sub}", "value": x, "reason": reason})
            else:
                marked += guard(v, here)
        elif key.endswith("_pct") and _beyond(v):
            reason = reason_for(key, metrics)
            metrics[key] = float("nan")
            metrics.setdefault(NOT_MEANINGFUL, {})[key] = reason
            marked.append({"metric": here, "value": v, "reason": reason})
        elif key.endswith("_pct") and isinstance(v, list):
            if any(_beyond(x) for x in v):
                reason = reason_for(key, metrics)
                metrics[key] = [float("nan")] * len(v)
                metrics.setdefault(NOT_MEANINGFUL, {})[key] = reason
                marked.append({"metric": here, "value": v, "reason": reason})
    return marked


def _beyond(x: Any) -> bool:
    return isinstance(x, int | float) and not isinstance(x, bool) and math.isfinite(x) \
        and abs(x) > LIMIT_PCT


def why_not(section: dict[str, Any], key: str) -> str | None:
    """The reason ``section[key]`` was marked, or None."""
    marks = section.get(NOT_MEANINGFUL)
    return marks.get(key) if isinstance(marks, dict) else None


__all__ = ["LIMIT_PCT", "NOT_MEANINGFUL", "guard", "reason_for", "why_not"]
