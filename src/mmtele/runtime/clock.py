"""A fixed-rate loop clock that reports how it kept time, without asserting it.

:meth:`TickClock.wait` sleeps until the next tick's deadline and records how late the tick
started. It does not spin: on a two-core machine running both sides and the relay, three
spinning loops would take the cores from each other; ``time.sleep`` overshoots by some tens of
microseconds instead, which the lateness figures show.
:meth:`TickClock.measure` brackets the tick's work and records its CPU time (the thread's, so a
stall of the machine does not count as cost). A tick that starts more than a period late is a
missed deadline; after a stall of more than ``max_backlog`` periods the clock starts afresh from
now instead of running the missed ticks back to back. :meth:`TickClock.stats` gives the
percentiles the runtime reports.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np


class TickClock:
    def __init__(self, period: float, n_max: int, max_backlog: int = 20) -> None:
        self.period = period
        self.max_backlog = max_backlog
        self.lateness = np.zeros(n_max)
        self.cost = np.zeros(n_max)
        self.n = 0
        self.missed = 0
        self.restarts = 0
        self._t0 = 0.0
        self._k = 0
        self._c0 = 0
        self.started_unix = 0.0

    def start(self, at_unix: float | None = None) -> None:
        """Start now, or at the wall-clock time ``at_unix`` (both sides of a run given the same
        start tick together)."""
        if at_unix is not None:
            while (wait := at_unix - time.time()) > 0.0:
                time.sleep(min(wait, 0.1))
        self.started_unix = time.time()
        self._t0 = time.perf_counter()
        self._k = 0

    def wait(self) -> float:
        """Sleep until the next tick is due; returns the time [s, perf_counter] it began."""
        deadline = self._t0 + self._k * self.period
        now = time.perf_counter()
        while now < deadline:
            time.sleep(deadline - now)
            now = time.perf_counter()
        late = now - deadline
        if self.n < self.lateness.shape[0]:
            self.lateness[self.n] = late
        if late > self.period:
            self.missed += 1
        if late > self.max_backlog * self.period:  # a stall: start afresh from now
            self._t0 = now - self._k * self.period
            self.restarts += 1
        self._k += 1
        return now

    def begin(self) -> None:
        self._c0 = time.thread_time_ns()

    def end(self) -> None:
        if self.n < self.cost.shape[0]:
            self.cost[self.n] = (time.thread_time_ns() - self._c0) * 1e-9
        self.n += 1

    def stats(self) -> dict[str, Any]:
        """CPU cost per tick and wall-clock lateness [µs]: p50, p99, max; missed deadlines."""
        n = min(self.n, self.cost.shape[0])

        def pct(x: np.ndarray) -> dict[str, float]:
            if x.size == 0:
                return {"p50_us": float("nan"), "p99_us": float("nan"), "max_us": float("nan")}
            return {"p50_us": float(np.percentile(x, 50) * 1e6),
                    "p99_us": float(np.percentile(x, 99) * 1e6), "max_us": float(x.max() * 1e6)}

        cost = pct(self.cost[:n])
        return {"ticks": int(self.n), "period_us": self.period * 1e6,
                "cpu_cost": cost,
                "cpu_cost_p99_fraction_of_period": cost["p99_us"] / (self.period * 1e6),
                "lateness": pct(self.lateness[:n]), "missed_deadlines": int(self.missed),
                "restarts_after_stall": int(self.restarts), "started_unix_s": self.started_unix}
