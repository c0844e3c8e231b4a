"""Where the first compile's time goes: numba's own compile events, from an empty cache.

    python benchmarks/compile_profile.py             # paper, into a fresh temporary cache

Builds ``paper`` (one second of it) with numba's cache pointed at an empty temporary folder,
runs its first ticks (which compile the fused loop and everything it calls), and prints, from
numba's own events (``numba.core.event``: ``numba:compile`` and ``numba:llvm_lock``):

- the first ticks' wall time, which is the compile;
- each compiled function's own time (typing and lowering, its callees' compiles taken out);
- each function the loop calls directly, with everything under it;
- how long the compiles held the LLVM lock, which is LLVM's optimisation and code generation.

Nothing is timed against a threshold; the figures are for finding where to cut.
"""

from __future__ import annotations

import argparse
import collections
import os
import tempfile
import time
import warnings

os.environ["NUMBA_CACHE_DIR"] = tempfile.mkdtemp(prefix="mmtele-compile-")  # before numba

from numba.core import event  # noqa: E402


def _name(ev: event.Event) -> str:
    d = ev.data.get("dispatcher") if isinstance(ev.data, dict) else None
    return f"{d.py_func.__module__}.{d.py_func.__qualname__}" if d is not None else "?"


def _spans(buffer: list[tuple[float, event.Event]]) -> list[tuple[float, float, str, int]]:
    """``(inclusive s, own s, function, depth)`` of every compile in the recorded events."""
    open_: list[tuple[float, str]] = []  # the compiles under way: start, function
    inner: list[float] = []  # the time of their callees' compiles so far
    rows = []
    for ts, ev in buffer:
        if ev.is_start:
            open_.append((ts, _name(ev)))
            inner.append(0.0)
            continue
        (t0, name), callees = open_.pop(), inner.pop()
        took = ts - t0
        rows.append((took, took - callees, name, len(open_)))
        if inner:
            inner[-1] += took
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="paper", help="the scenario to compile")
    parser.add_argument("--top", type=int, default=20, help="rows per table")
    args = parser.parse_args()
    warnings.simplefilter("ignore")
    compiles, lock = event.RecordingListener(), event.RecordingListener()
    event.register("numba:compile", compiles)
    event.register("numba:llvm_lock", lock)

    from mmtele.scenario import load_scenario
    from mmtele.simulation import build

    sim = build(load_scenario(args.scenario, ["duration=1"]), keep=False)
    t0 = time.perf_counter()
    sim.advance(10)
    print(f"{args.scenario}: first ticks {time.perf_counter() - t0:.1f} s from an empty cache")
    rows = _spans(compiles.buffer)
    own: collections.defaultdict[str, float] = collections.defaultdict(float)
    under_loop: collections.defaultdict[str, float] = collections.defaultdict(float)
    for took, mine, name, depth in rows:
        own[name] += mine
        if depth == 1:
            under_loop[name] += took
    print(f"{len(rows)} compiles; each function's own time (s):")
    for name, s in sorted(own.items(), key=lambda kv: -kv[1])[:args.top]:
        print(f"  {s:7.1f}  {name}")
    print("what the top-level function calls, with everything under it (s):")
    for name, s in sorted(under_loop.items(), key=lambda kv: -kv[1])[:args.top]:
        print(f"  {s:7.1f}  {name}")
    held = 0.0
    starts: list[float] = []
    for ts, ev in lock.buffer:
        if ev.is_start:
            starts.append(ts)
        else:
            held += ts - starts.pop()
    print(f"the LLVM lock held {held:.1f} s in all")


if __name__ == "__main__":
    main()
