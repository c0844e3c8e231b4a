"""A run's ``metrics.json`` flattened into one row of the sweep's table.

Nested keys join with ``.`` (``headline.inertial_error_fast_pct``); a metric's unit is the
suffix its name already carries (``_pct``, ``_s``, ``_ms``, ``_N``, ``_kg``...). Numbers and
booleans become float columns (NaN where a run has none), strings stay strings, lists of
numbers become one column per entry (``.0``, ``.1``...); anything else is left out. The swept
keys come first, as ``sweep.<key>`` (their values as written, and in SI as ``sweep.<key>.si``
where they carry a unit).
"""

from __future__ import annotations

import math
from typing import Any

from mmtele.units import _QUANTITY, UNITS


def flatten(metrics: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    """``metrics`` as ``{dotted.key: float | str}``."""
    out: dict[str, Any] = {}
    for k, v in metrics.items():
        name = f"{prefix}{k}"
        if isinstance(v, dict):
            out.update(flatten(v, name + "."))
        elif isinstance(v, bool):
            out[name] = float(v)
        elif isinstance(v, int | float):
            out[name] = float(v)
        elif v is None:
            out[name] = math.nan
        elif isinstance(v, str):
            out[name] = v
        elif isinstance(v, list) and v and all(isinstance(x, int | float) and
                                               not isinstance(x, bool) for x in v):
            if len(v) <= 16:
                for i, x in enumerate(v):
                    out[f"{name}.{i}"] = float(x)
    return out


def si_value(value: Any) -> float | None:
    """A swept value in SI (a number as is, a quantity converted), or None."""
    if isinstance(value, bool):
        return float(value)
    if isinstance(value, int | float):
        return float(value)
    if isinstance(value, str):
        m = _QUANTITY.match(value)
        if m is not None:
            number, unit = float(m.group(1)), m.group(2)
            if not unit:
                return number
            for table in UNITS.values():
                if unit in table:
                    return number * table[unit]
    return None


def row(values: dict[str, Any], seed: int, key: str, metrics: dict[str, Any]) -> dict[str, Any]:
    """The table's row of one run."""
    out: dict[str, Any] = {"run": key, "seed": float(seed)}
    for k, v in values.items():
        out[f"sweep.{k}"] = v if isinstance(v, str) else float(v) if isinstance(
            v, int | float) else str(v)
        si = si_value(v)
        if isinstance(v, str) and si is not None:
            out[f"sweep.{k}.si"] = si
    out.update(flatten(metrics))
    return out


__all__ = ["flatten", "row", "si_value"]
