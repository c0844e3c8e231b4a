"""A fixed-rate loop clock that reports how it kept time, without asserting it; compiled, so a
side's compiled loop keeps time without leaving compiled code.

:func:`clock_wait` sleeps until the next tick's deadline (``clock_nanosleep`` on
``CLOCK_MONOTONIC`` with an absolute deadline, the clock ``time.perf_counter`` reads) and records
how late the tick started. It does not spin: on a two-core machine running both sides and the
relay, three spinning loops would take the cores from each other. Nor does it shorten the
kernel's timer slack (50 us by default): tried on that machine, waking all three loops at the
same microsecond made them contend for the two cores at every tick, and missed deadlines rose
tenfold. :func:`clock_begin` and
:func:`clock_end` bracket the tick's work and record its CPU time (the thread's, so the time the
thread is not running does not count). A tick that starts more than a period late is a missed
deadline; after a stall of more than ``max_backlog`` periods the clock starts afresh from now
instead of running the missed ticks back to back. :class:`TickClock` holds the clock's arrays
for Python callers (the relay, tests) and gives the percentiles the runtime reports.

The system calls are made from compiled code through numba's external functions (resolved by
symbol, so the compiled code caches); measured on a two-core machine, a tick that does nothing
then costs 0.3 us at the median and 2 us at the 99th percentile, against 4.5 and 50 us through
the interpreter, whose memory is cold after every sleep.

On a virtual machine the guest cannot see the time its virtual CPU is descheduled by the host:
a thread's CPU clock keeps running then, so such pauses count as cost. ``benchmarks/live_tick.py``
measures how much of this machine's time is lost that way.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np
from numba import njit, types
from numba.core import cgutils
from numba.extending import intrinsic
from numpy.typing import NDArray

CLOCK_REALTIME = 0
CLOCK_MONOTONIC = 1
CLOCK_THREAD_CPUTIME_ID = 3
TIMER_ABSTIME = 1

_clock_gettime: Any = types.ExternalFunction("clock_gettime",
                                             types.int32(types.int32, types.voidptr))
_clock_nanosleep: Any = types.ExternalFunction(
    "clock_nanosleep", types.int32(types.int32, types.int32, types.voidptr, types.voidptr))
_write: Any = types.ExternalFunction("write", types.intp(types.int32, types.voidptr, types.intp))


def _data_typing(typingctx: Any, arr: Any) -> Any:
    """The data pointer of an array, for a system call."""
    sig = types.voidptr(arr)

    def codegen(context: Any, builder: Any, sig: Any, args: Any) -> Any:
        ary = context.make_array(sig.args[0])(context, builder, args[0])
        return builder.bitcast(ary.data, cgutils.voidptr_t)
    return sig, codegen


_data: Any = intrinsic(_data_typing)


def _null_typing(typingctx: Any) -> Any:
    sig = types.voidptr()

    def codegen(context: Any, builder: Any, sig: Any, args: Any) -> Any:
        return cgutils.voidptr_t(None)
    return sig, codegen


_null: Any = intrinsic(_null_typing)


def _load_acquire_typing(typingctx: Any, arr: Any, i: Any) -> Any:
    """``arr[i]`` of an int64 array, read with acquire ordering: a value another thread writes
    while this compiled code runs without the GIL (the inbox ring's count of frames written)."""
    sig = types.int64(arr, i)

    def codegen(context: Any, builder: Any, sig: Any, args: Any) -> Any:
        ary = context.make_array(sig.args[0])(context, builder, args[0])
        ptr = builder.gep(ary.data, [args[1]])
        return builder.load_atomic(ptr, "acquire", 8)
    return sig, codegen


load_acquire: Any = intrinsic(_load_acquire_typing)


def _store_release_typing(typingctx: Any, arr: Any, i: Any, v: Any) -> Any:
    """``arr[i] = v`` of an int64 array, written with release ordering (the outbox's count)."""
    sig = types.void(arr, i, v)

    def codegen(context: Any, builder: Any, sig: Any, args: Any) -> Any:
        ary = context.make_array(sig.args[0])(context, builder, args[0])
        ptr = builder.gep(ary.data, [args[1]])
        builder.store_atomic(args[2], ptr, "release", 8)
        return context.get_dummy_value()
    return sig, codegen


store_release: Any = intrinsic(_store_release_typing)


@njit(cache=True, nogil=True)
def now_ns(clock: int, ts: NDArray[np.int64]) -> int:
    """``clock_gettime(clock)`` [ns]; ``ts`` is a scratch array of two int64."""
    _clock_gettime(clock, _data(ts))
    return int(ts[0] * 1_000_000_000 + ts[1])


@njit(cache=True, nogil=True)
def sleep_until(deadline_ns: int, ts: NDArray[np.int64]) -> None:
    """Sleep until ``CLOCK_MONOTONIC`` reads ``deadline_ns`` (at once if it has passed)."""
    ts[0] = deadline_ns // 1_000_000_000
    ts[1] = deadline_ns % 1_000_000_000
    while _clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, _data(ts), _null()) != 0:
        pass  # interrupted by a signal: sleep again to the same deadline


@njit(cache=True, nogil=True)
def notify(fd: int, one: NDArray[np.uint64]) -> None:
    """Add one to the eventfd ``fd`` (wakes the thread that reads it); ``one`` holds 1."""
    if fd >= 0:
        _write(fd, _data(one), 8)


# the clock's state, in one int64 array
C_T0, C_K, C_N, C_MISSED, C_RESTARTS, C_PERIOD, C_BACKLOG, C_CPU0, C_SIZE = range(9)


@njit(cache=True, nogil=True)
def clock_wait(clk: NDArray[np.int64], lateness: NDArray[np.int64],
               ts: NDArray[np.int64]) -> int:
    """Sleep until the next tick is due; returns the time it began [ns, CLOCK_MONOTONIC]."""
    period = clk[C_PERIOD]
    deadline = clk[C_T0] + clk[C_K] * period
    sleep_until(deadline, ts)
    now = now_ns(CLOCK_MONOTONIC, ts)
    late = now - deadline
    if clk[C_N] < lateness.shape[0]:
        lateness[clk[C_N]] = late
    if late > period:
        clk[C_MISSED] += 1
    if late > clk[C_BACKLOG] * period:  # a stall: start afresh from now
        clk[C_T0] = now - clk[C_K] * period
        clk[C_RESTARTS] += 1
    clk[C_K] += 1
    return now


@njit(cache=True, nogil=True)
def clock_begin(clk: NDArray[np.int64], ts: NDArray[np.int64]) -> None:
    clk[C_CPU0] = now_ns(CLOCK_THREAD_CPUTIME_ID, ts)


@njit(cache=True, nogil=True)
def clock_end(clk: NDArray[np.int64], cost: NDArray[np.int64], ts: NDArray[np.int64]) -> None:
    if clk[C_N] < cost.shape[0]:
        cost[clk[C_N]] = now_ns(CLOCK_THREAD_CPUTIME_ID, ts) - clk[C_CPU0]
    clk[C_N] += 1


@njit(cache=True, nogil=True)
def _spin(seconds: float, gap_ns: int, ts: NDArray[np.int64]) -> tuple[int, int, int, int]:
    t = now_ns(CLOCK_MONOTONIC, ts)
    c = now_ns(CLOCK_THREAD_CPUTIME_ID, ts)
    end = t + int(seconds * 1e9)
    charged = 0  # pauses the thread's CPU clock ran through: the guest did not see them
    count = 0
    other = 0  # pauses it did not: the guest ran something else
    longest = 0
    while t < end:
        now = now_ns(CLOCK_MONOTONIC, ts)
        cpu = now_ns(CLOCK_THREAD_CPUTIME_ID, ts)
        gap = now - t
        if gap > gap_ns:
            if cpu - c > gap // 2:
                charged += gap
                count += 1
                longest = max(longest, gap)
            else:
                other += gap
        t = now
        c = cpu
    return charged, count, longest, other


def host_pauses(seconds: float = 1.0, gap: float = 50e-6) -> dict[str, float]:
    """Spin for ``seconds`` and report the pauses over ``gap`` [s] this thread's CPU clock ran
    through: their share of the time [%], their number per second and the longest [us]. A loop
    that only reads the clocks has nothing to wait for, so such a pause is time the thread was
    charged for and did not run: on a virtual machine, the host descheduling the guest, which the
    guest cannot see. A tick they hit counts them as its cost. (Pauses in which the guest ran
    another thread do not count on the thread's clock; their share is ``other_pct``.)"""
    charged, count, longest, other = _spin(seconds, int(gap * 1e9),
                                           np.zeros(2, dtype=np.int64))
    return {"seconds": seconds, "lost_pct": 100.0 * charged * 1e-9 / seconds,
            "per_second": count / seconds, "longest_us": longest * 1e-3,
            "other_pct": 100.0 * other * 1e-9 / seconds}


class TickClock:
    """The clock's arrays, and its figures: ``period`` [s], room for ``n_max`` ticks."""

    def __init__(self, period: float, n_max: int, max_backlog: int = 20) -> None:
        self.period = period
        self.clk = np.zeros(C_SIZE, dtype=np.int64)
        self.clk[C_PERIOD] = int(round(period * 1e9))
        self.clk[C_BACKLOG] = max_backlog
        self.lateness_ns = np.zeros(n_max, dtype=np.int64)
        self.cost_ns = np.zeros(n_max, dtype=np.int64)
        self.ts = np.zeros(2, dtype=np.int64)
        self.started_unix = 0.0
        self.thread_cpu_s = 0.0  # the loop thread's CPU time over the run, set by its runner
        self.pauses: dict[str, float] | None = None  # host_pauses() before the start, if taken

    @property
    def n(self) -> int:
        return int(self.clk[C_N])

    @property
    def missed(self) -> int:
        return int(self.clk[C_MISSED])

    @property
    def restarts(self) -> int:
        return int(self.clk[C_RESTARTS])

    def start(self, at_unix: float | None = None) -> None:
        """Start now, or at the wall-clock time ``at_unix`` (both sides of a run given the same
        start tick together)."""
        if at_unix is not None:
            while (wait := at_unix - time.time()) > 0.0:
                time.sleep(min(wait, 0.1))
        self.started_unix = time.time()
        self.clk[C_T0] = time.perf_counter_ns()
        self.clk[C_K] = 0

    def wait(self) -> float:
        """Sleep until the next tick is due; returns the time [s, perf_counter] it began."""
        return clock_wait(self.clk, self.lateness_ns, self.ts) * 1e-9

    def begin(self) -> None:
        clock_begin(self.clk, self.ts)

    def end(self) -> None:
        clock_end(self.clk, self.cost_ns, self.ts)

    def stats(self) -> dict[str, Any]:
        """CPU cost per tick and wall-clock lateness [us]: p50, p99, max; missed deadlines."""
        n = min(self.n, self.cost_ns.shape[0])

        def pct(x: np.ndarray) -> dict[str, float]:
            if x.size == 0:
                return {"p50_us": float("nan"), "p99_us": float("nan"), "max_us": float("nan")}
            return {"p50_us": float(np.percentile(x, 50) * 1e-3),
                    "p99_us": float(np.percentile(x, 99) * 1e-3), "max_us": float(x.max() * 1e-3)}

        cost = pct(self.cost_ns[:n])
        out = {"ticks": int(self.n), "period_us": self.period * 1e6,
               "cpu_cost": cost,
               "cpu_cost_mean_us": float(self.cost_ns[:n].mean() * 1e-3) if n else float("nan"),
               "cpu_cost_p99_fraction_of_period": cost["p99_us"] / (self.period * 1e6),
               "lateness": pct(self.lateness_ns[:n]), "missed_deadlines": int(self.missed),
               "restarts_after_stall": int(self.restarts), "started_unix_s": self.started_unix}
        if self.thread_cpu_s > 0.0 and n:
            out["loop_thread_cpu_per_tick_us"] = self.thread_cpu_s / self.n * 1e6
        return out

