"""Quantities with units in scenario files.

A scenario value may be a plain number, taken in the SI unit of its key (``mass: 0.305`` is
kilograms), or a string with a unit (``mass: 305 g``, ``delay: 50 ms``). A unit of the
wrong kind (``mass: 3 m``) is rejected with a message that names the kinds that would fit.
"""

from __future__ import annotations

import math
import re
from typing import Annotated, Any

from pydantic import BeforeValidator

UNITS: dict[str, dict[str, float]] = {
    "length": {"m": 1.0, "cm": 1e-2, "mm": 1e-3, "um": 1e-6, "µm": 1e-6},
    "time": {"s": 1.0, "ms": 1e-3, "us": 1e-6, "µs": 1e-6, "min": 60.0},
    "frequency": {"Hz": 1.0, "kHz": 1e3, "mHz": 1e-3},
    "mass": {"kg": 1.0, "g": 1e-3},
    "force": {"N": 1.0, "mN": 1e-3},
    "velocity": {"m/s": 1.0, "mm/s": 1e-3, "cm/s": 1e-2},
    "acceleration": {"m/s^2": 1.0, "m/s2": 1.0, "mm/s^2": 1e-3, "g0": 9.80665},
    "angle": {"rad": 1.0, "deg": math.pi / 180.0},
    "stiffness": {"N/m": 1.0, "N/mm": 1e3},
    "damping": {"N*s/m": 1.0, "Ns/m": 1.0},
    "rate": {"1/s": 1.0},
    "pressure": {"Pa": 1.0, "kPa": 1e3, "MPa": 1e6},
}

_QUANTITY = re.compile(r"^\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*(\S*)\s*$")


def parse_quantity(value: Any, kind: str) -> float:
    """Convert ``value`` (a number, or a string with a unit of ``kind``) to SI."""
    if isinstance(value, bool):
        raise ValueError(f"expected a {kind}, got a boolean")
    if isinstance(value, int | float):
        return float(value)
    if isinstance(value, str):
        match = _QUANTITY.match(value)
        if match is None:
            raise ValueError(f"expected a {kind} such as '1.5 {next(iter(UNITS[kind]))}', "
                             f"got {value!r}")
        number, unit = float(match.group(1)), match.group(2)
        si = next(iter(UNITS[kind]))
        if unit == "":
            return number
        if unit not in UNITS[kind]:
            kinds = [k for k, table in UNITS.items() if unit in table]
            found = f" ('{unit}' is a unit of {kinds[0]})" if kinds else ""
            raise ValueError(
                f"unit '{unit}' is not a unit of {kind}{found}; use one of "
                f"{', '.join(UNITS[kind])} (plain numbers are in {si})"
            )
        return number * UNITS[kind][unit]
    raise ValueError(f"expected a {kind}, got {type(value).__name__}")


def _quantity(kind: str) -> Any:
    return Annotated[float, BeforeValidator(lambda v: parse_quantity(v, kind))]


Length = _quantity("length")
Time = _quantity("time")
Frequency = _quantity("frequency")
Mass = _quantity("mass")
Force = _quantity("force")
Velocity = _quantity("velocity")
Acceleration = _quantity("acceleration")
Angle = _quantity("angle")
Stiffness = _quantity("stiffness")
Damping = _quantity("damping")
Rate = _quantity("rate")
Pressure = _quantity("pressure")
