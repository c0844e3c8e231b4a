"""What a scenario implies about the simulated plant, beyond its keys: its stiffest mode (which
bounds the integrator's time step). The formulas live here, apart from the schema that checks
them; ``sc`` is a :class:`~mmtele.scenario.schema.Scenario` (not imported: the schema calls
this)."""

from __future__ import annotations

import math
from typing import Any


def stiffest_mode(sc: Any) -> float:
    """Highest natural frequency [rad/s] of the plant at the held grip (linearised)."""
    obj = sc.object
    x = 0.5 * (obj.width - sc.operator.hold_width)
    for g in sc.operator.grip:
        x = max(x, 0.5 * (obj.width - sc.operator.hold_width + g.amplitude))
    c = obj.contact
    k_contact = c.K if c.model == "kelvin_voigt" else c.n * c.K * x ** (c.n - 1.0)
    for ch in obj.changes:
        K, n = ch.K or c.K, ch.n or c.n
        k_contact = max(k_contact, K if c.model == "kelvin_voigt" else n * K * x ** (n - 1.0))
    k_contact += sum(b.k for b in c.relax)  # a relaxing branch adds its spring at once
    m = obj.mass
    M = sc.robot.ee_mass
    mu_red = m * M / (m + M)
    modes = [math.sqrt(obj.friction.stiffness / mu_red), math.sqrt(sc.robot.kp / M)]
    if obj.shift:
        modes.append(math.sqrt(2.0 * k_contact / mu_red))
    return max(modes)
