"""What the analysis can hold, checked before a run starts (no numba, no pyarrow: the command
line's process checks it while it is still lean)."""

from __future__ import annotations

from mmtele.errors import ScenarioError
from mmtele.scenario import Scenario

MAX_WINDOW_TICKS = 600_000
"""The most ticks of an analysis window the analysis holds at once (10 minutes at 1 kHz, some
90 MB for the window's columns): every other metric is computed a block at a time. A run whose
window is longer is refused before it starts (:func:`check_analysable`)."""


def check_analysable(sc: Scenario) -> None:
    """Refuse a scenario whose analysis windows the analysis could not hold, before it runs."""
    for kind in ("inertial", "flexible"):
        for name, (a, b) in sc.windows(kind).items():
            ticks = sc.ticks(min(b, sc.duration) - a)
            if ticks > MAX_WINDOW_TICKS:
                raise ScenarioError(
                    f"the {kind} analysis window {name!r} spans {ticks * sc.dt:g} s; the "
                    f"analysis holds at most {MAX_WINDOW_TICKS * sc.dt:g} s of a window: name "
                    f"shorter windows (analysis.{kind}_windows)")
