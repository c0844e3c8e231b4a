"""CPU cost of a live side's tick at 1 kHz: the compiled loop the runtime runs, against the same
compiled tick called once per tick from a Python loop (the runtime's earlier design), in the same
run; and what this machine charges for sleeping.

Each side runs alone, without a link (the frames' I/O is the same in both loops: rings the link's
threads serve), for ``--seconds`` at 1 kHz, sleeping between ticks as a live side does. The
figures are the thread's CPU time per tick, p50 / p99 / max [us], and their ratio. Two readings
of the machine give the context:

- the CPU time a bare ``time.sleep`` of 0.9 ms costs (on a virtual machine, the exits of its
  virtual CPU through the host);
- the share of a spinning thread's time lost to pauses of over 50 us: on a virtual machine the
  guest cannot see the host descheduling it, so these count as the thread's CPU time, and any
  tick they hit looks that much dearer;
- a null tick beside each side: a compiled loop on the same clock, sleeping to the same
  deadlines, whose tick only sums memory for the side's median CPU time. Its tail is what the
  machine adds to any tick of that length (the sleep's cold caches, interrupts, the host's
  pauses); the side's p99 beyond it is the tick's own.

With ``--select`` the robot side also runs with all three contact classes side by side
(``estimation.flexible.method: select``, the relaxing bank among them), against the scenario's
own method in the same run.

With ``--mujoco`` (the mujoco extra) the robot side on the MuJoCo Panda too: its two compiled
halves around MuJoCo's step in the Python loop the runtime runs for that backend, at 1 kHz with
its sleeps, and the same ticks back to back (no sleep: caches warm), against the robot side on
the simulated plant in the same run.

    python benchmarks/live_tick.py [--seconds 8] [--mujoco] [--select] [--json FILE]
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import Any

import numpy as np
from numba import njit

from mmtele.runtime.clock import TickClock, clock_begin, clock_end, clock_wait
from mmtele.runtime.sides import LiveOperatorSide, LiveRobotSide, run_side, warm_up
from mmtele.scenario import load_scenario


def pct(ns: np.ndarray) -> dict[str, float]:
    us = ns * 1e-3
    return {"p50_us": float(np.percentile(us, 50)), "p99_us": float(np.percentile(us, 99)),
            "max_us": float(us.max())}


def python_loop(side: LiveOperatorSide | LiveRobotSide, n: int) -> np.ndarray:
    """The compiled tick called from a Python loop, on the same clock."""
    clock = TickClock(side.sc.dt, n)
    clock.start()
    cost = np.zeros(n, dtype=np.int64)
    for k in range(n):
        now = clock.wait()
        c0 = time.thread_time_ns()
        side.tick(k, now, [])
        cost[k] = time.thread_time_ns() - c0
    return cost


@njit(nogil=True)
def _null_loop(clk: np.ndarray, lateness: np.ndarray, cost: np.ndarray, ts: np.ndarray,
               n: int, buf: np.ndarray, m: int, wait: bool) -> float:
    """``n`` null ticks: each sums the first ``m`` values of ``buf`` (memory a tick touches),
    on the runtime's clock (sleeping to each deadline if ``wait``), its CPU time recorded."""
    acc = 0.0
    for k in range(n):
        if wait:
            clock_wait(clk, lateness, ts)
        clock_begin(clk, ts)
        for i in range(m):
            acc += buf[i]
        buf[k % m] = acc * 1e-300  # a store, so the sum is not hoisted out of the loop
        clock_end(clk, cost, ts)
    return acc


def null_tick(median_us: float, n: int, period: float) -> dict[str, float]:
    """A tick that does nothing but touch memory for ``median_us`` of CPU at the median, in the
    same sleep-and-wake loop as a side's: its tail is the machine's, not the tick's."""
    buf = np.random.default_rng(0).random(1 << 18)  # 2 MB: more than any side's state
    m = 4096
    for _ in range(6):  # calibrated back to back, where the caches stay warm
        clock = TickClock(period, 2000)
        _null_loop(clock.clk, clock.lateness_ns, clock.cost_ns, clock.ts, 2000, buf, m, False)
        got = float(np.median(clock.cost_ns[200:2000])) * 1e-3
        m = int(min(max(m * median_us / max(got, 1e-3), 16), buf.shape[0]))
    clock = TickClock(period, n)
    clock.start()
    _null_loop(clock.clk, clock.lateness_ns, clock.cost_ns, clock.ts, n, buf, m, True)
    return pct(clock.cost_ns[n // 10:n])


def machine(seconds: float) -> dict[str, float]:
    n = int(seconds * 1000)
    c0 = time.process_time()
    for _ in range(n):
        time.sleep(0.0009)
    sleep_cpu = (time.process_time() - c0) / n * 1e6
    pc = time.perf_counter
    t_end = pc() + seconds
    last = pc()
    lost = 0.0
    while (now := pc()) < t_end:
        if now - last > 50e-6:
            lost += now - last
        last = now
    return {"sleep_0.9ms_cpu_us": sleep_cpu, "spin_time_lost_to_pauses_pct": 100 * lost / seconds}


def _agreed(side: Any) -> Any:
    side.agree(1)  # a session, as after a handshake: the side encodes and sends its frames
    return side


def mujoco_robot(seconds: float) -> dict[str, Any]:
    """The robot side on the MuJoCo robot: live (the runtime's loop, sleeping) and back to back,
    CPU per tick [us]."""
    from mmtele.backends.mujoco_frames import choose_gl

    choose_gl()
    sc = load_scenario("live", ["robot.backend=mujoco"])
    warm_up(sc)
    n = int(seconds / sc.dt)
    skip = n // 10
    live = run_side(_agreed(LiveRobotSide(sc, n)), None, n).cost_ns[skip:]
    side = _agreed(LiveRobotSide(sc, n))
    cost = np.zeros(n, dtype=np.int64)
    for k in range(n):  # back to back
        c0 = time.thread_time_ns()
        side.tick(k, k * sc.dt, [])
        cost[k] = time.thread_time_ns() - c0
    return {"live": pct(live), "back_to_back": pct(cost[skip:])}


def select_robot(seconds: float, own: dict[str, float]) -> dict[str, Any]:
    """The robot side with the three contact classes side by side (``select``): its compiled
    loop's CPU per tick [us] and its ratios to the scenario's own method's (``own``), measured in
    the same run."""
    sc = load_scenario("live", ["estimation.flexible.method=select"])
    warm_up(sc)
    n = int(seconds / sc.dt)
    c = pct(run_side(_agreed(LiveRobotSide(sc, n)), None, n).cost_ns[n // 10:])
    z = null_tick(c["p50_us"], n, sc.dt)
    out = {"compiled_loop": c, "null_tick": z, "p99_over_null_us": c["p99_us"] - z["p99_us"],
           "ratio_p50_to_own": c["p50_us"] / own["p50_us"],
           "ratio_p99_to_own": c["p99_us"] / own["p99_us"]}
    print(f"robot, select: compiled loop p50 {c['p50_us']:5.1f} p99 {c['p99_us']:6.1f} us, "
          f"{out['ratio_p50_to_own']:.2f}x / {out['ratio_p99_to_own']:.2f}x the scenario's own "
          f"method; null tick p99 {z['p99_us']:6.1f} us")
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=8.0)
    ap.add_argument("--json", type=Path)
    ap.add_argument("--mujoco", action="store_true",
                    help="also the robot side on the MuJoCo robot (the mujoco extra)")
    ap.add_argument("--select", action="store_true",
                    help="also the robot side with estimation.flexible.method=select (all three "
                    "contact classes, the relaxing bank among them), against the scenario's own "
                    "method in the same run")
    args = ap.parse_args()
    sc = load_scenario("live")
    warm_up(sc)
    n = int(args.seconds / sc.dt)
    skip = n // 10  # the first ticks, while the caches settle
    out: dict[str, Any] = {"ticks": n}
    for name, kind in (("operator", LiveOperatorSide), ("robot", LiveRobotSide)):
        compiled = run_side(_agreed(kind(sc, n)), None, n).cost_ns[skip:]
        python = python_loop(_agreed(kind(sc, n)), n)[skip:]
        c, p = pct(compiled), pct(python)
        z = null_tick(c["p50_us"], n, sc.dt)
        out[name] = {"compiled_loop": c, "python_loop": p, "null_tick": z,
                     "ratio_p50": p["p50_us"] / c["p50_us"], "ratio_p99": p["p99_us"] / c["p99_us"],
                     "p99_over_null_us": c["p99_us"] - z["p99_us"]}
        print(f"{name:8s} compiled loop p50 {c['p50_us']:5.1f} p99 {c['p99_us']:6.1f} us | "
              f"Python loop p50 {p['p50_us']:5.1f} p99 {p['p99_us']:6.1f} us | "
              f"{out[name]['ratio_p50']:.1f}x / {out[name]['ratio_p99']:.1f}x")
        print(f"{'':8s} a null tick of the same median: p50 {z['p50_us']:5.1f} p99 "
              f"{z['p99_us']:6.1f} us; the side's p99 beyond it: "
              f"{out[name]['p99_over_null_us']:+.1f} us")
        # the ticks that send a parameter frame (the robot side's, every 1 / packet_rate)
        every = int(round(1.0 / (sc.estimation.packet_rate * sc.dt)))
        k = np.arange(skip, n)
        with_frame = pct(compiled[(k % every) == 0])
        others = pct(compiled[(k % every) != 0])
        out[name]["ticks_of_a_parameter_frame"] = with_frame
        out[name]["other_ticks"] = others
        print(f"{'':8s} every {every}th tick (a parameter frame's): p50 {with_frame['p50_us']:5.1f}"
              f" p99 {with_frame['p99_us']:6.1f} us; the others p50 {others['p50_us']:5.1f} "
              f"p99 {others['p99_us']:6.1f} us")
    if args.select:
        out["robot_select"] = select_robot(args.seconds, out["robot"]["compiled_loop"])
    if args.mujoco:
        mj = out["robot_mujoco"] = mujoco_robot(args.seconds)
        sim = out["robot"]["compiled_loop"]
        for how in ("live", "back_to_back"):
            c = mj[how]
            print(f"robot on MuJoCo, {how.replace('_', ' '):12s} p50 {c['p50_us']:5.0f} p99 "
                  f"{c['p99_us']:6.0f} us | {c['p50_us'] / sim['p50_us']:.0f}x the simulated "
                  "plant's compiled loop at p50")
    out["machine"] = machine(min(args.seconds, 4.0))
    m = out["machine"]
    print(f"machine: a 0.9 ms sleep costs {m['sleep_0.9ms_cpu_us']:.0f} us of CPU; a spinning "
          f"thread loses {m['spin_time_lost_to_pauses_pct']:.1f} % of its time to pauses > 50 us")
    if args.json:
        args.json.write_text(json.dumps(out, indent=2) + "\n", encoding="utf-8")


if __name__ == "__main__":
    main()
