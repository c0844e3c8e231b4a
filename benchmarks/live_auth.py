"""What authentication and the receivers' checks add to a live side's tick, on both sides, in the
same run with and without them.

Both sides run in lockstep in one process, on the live runtime's own objects: each tick the
operator side's command goes to the robot side, and each parameter frame comes back.

- **with**: as a live side runs. The sender's link thread tags every frame
  (:meth:`Tagger.seal`, keyed BLAKE2b), and the receiver's link thread checks the tag and the
  session (:meth:`Guard.on_frame`) before the frame enters the inbox. The compiled receiver
  applies the scenario's field box.
- **without**: the frames go straight into the peer's inbox, with no tag. The receivers have an
  open box: their range comparisons run against infinite bounds (the speed norm stays), so that
  part's cost is measured apart, as the compiled check alone on a command frame.

Per side and per tick, the time [us] of what that side's threads do for the tick: for the robot
side, checking the arriving command, its tick, and tagging a parameter frame when it sends one;
for the operator side, its tick, tagging its command, and checking a parameter frame when one
arrives. The time is wall time on an otherwise idle thread. The figures are the p50 and p99 of
each and the added cost, "with" minus "without", at the median. That end-to-end difference is
as noisy as this machine (a few us between runs), so the work itself is also timed per frame in
tight interleaved loops (the guard's check into the inbox against a bare push, and tagging) and
summed per tick: the robot side checks a command every tick and tags a parameter frame every
tenth; the operator side the reverse. The target is at most 10 us added per tick at the
median. The two safety rules in the ticks, the operator side's slew limit on the device's forces
and the robot side's grip rule on a faded link, are timed the same way, each against the same
compiled loop without it.

    python benchmarks/live_auth.py [--ticks 20000] [--json FILE]
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import Any

import numpy as np

from mmtele.channel.checks import fields_ok, open_box
from mmtele.runtime.auth import Tagger
from mmtele.runtime.handshake import OperatorGuard, RobotGuard
from mmtele.runtime.sides import LiveOperatorSide, LiveRobotSide, pair, warm_up
from mmtele.scenario import load_scenario

SESSION = 0x5EED_0000_0000_0001


def _run(sc: Any, n: int, secured: bool) -> dict[str, np.ndarray]:
    op, robot = pair(LiveOperatorSide(sc, n), LiveRobotSide(sc, n), SESSION)
    if not secured:
        for side in (op, robot):
            box = side.rx.box
            b = open_box()
            # in place: the side's compiled tick reads these arrays
            box.lo[:], box.hi[:], box.nan_ok[:] = b.lo, b.hi, b.nan_ok
    key = b"\x07" * 32
    tag_op, tag_robot = Tagger(key), Tagger(key)
    g_robot = RobotGuard(robot, tag_robot, lambda _b: None, sc.link_timeout)
    g_op = OperatorGuard(op, tag_op, lambda _b: None, sc.link_timeout)
    g_robot.session = g_op.session = SESSION
    t_op = np.empty(n)
    t_robot = np.empty(n)
    pc = time.perf_counter
    ns = time.perf_counter_ns
    back: bytes | None = None
    t0 = pc()
    for k in range(n):
        now = t0 + k * sc.dt
        a = ns()
        cmd = op.tick(k, now, [], wall=now)
        wire_cmd = tag_op.seal(cmd) if secured and cmd is not None else cmd
        if back is not None:  # the parameter frame the robot side sent last tick arrives
            if secured:
                g_op.on_frame(now, back)
            else:
                op.inbox.push(now, back)
        b = ns()
        if wire_cmd is not None:
            if secured:
                g_robot.on_frame(now, wire_cmd)
            else:
                robot.inbox.push(now, wire_cmd)
        par = robot.tick(k, now, [], wall=now)
        back = (tag_robot.seal(par) if secured else par) if par is not None else None
        c = ns()
        t_op[k] = (b - a) * 1e-3
        t_robot[k] = (c - b) * 1e-3
    assert robot.rx.accepted > 0.99 * n and op.rx.accepted > 0.9 * robot.summary()["params_sent"]
    return {"operator": t_op, "robot": t_robot}


def _check_cost(sc: Any, reps: int = 200_000) -> float:
    """The compiled field check on one command frame [ns]."""
    from mmtele.channel.checks import box_for
    from mmtele.channel.packets import KIND_COMMAND, CommandPacket

    b = box_for(KIND_COMMAND, sc.safety)
    row = np.zeros(int(CommandPacket.N_FIELDS))
    row[CommandPacket.P:CommandPacket.P + 3] = (0.45, 0.0, 0.35)
    row[CommandPacket.W] = 0.05
    from numba import njit

    @njit(cache=False)
    def loop(reps: int, row: np.ndarray, lo: np.ndarray, hi: np.ndarray, nan_ok: np.ndarray,
             speed: float) -> int:
        ok = 0
        for i in range(reps):
            row[2] = 0.45 + 1e-9 * (i & 7)
            ok += fields_ok(KIND_COMMAND, row, row.shape[0], lo, hi, nan_ok, speed)
        return ok

    loop(10, row, b.lo, b.hi, b.nan_ok, b.speed)
    t = time.perf_counter_ns()
    loop(reps, row, b.lo, b.hi, b.nan_ok, b.speed)
    return (time.perf_counter_ns() - t) / reps


def _safety_cost(sc: Any, reps: int = 200_000) -> dict[str, float]:
    """The two per-tick safety rules, each in a compiled loop against the same loop without it
    [ns]: the operator side's slew limit on the device's four forces, and the robot side's grip
    rule on the commanded width (alternating a healthy and a faded command, so both branches
    run)."""
    from numba import njit

    from mmtele.operator.render import slew
    from mmtele.robot.safety import ReflexParams, grip_guard, safety_state

    @njit(cache=False)
    def slewed(reps: int, step: float, on: bool) -> float:
        f = np.zeros(4)
        acc = 0.0
        for i in range(reps):
            for j in range(4):
                target = 0.3 * ((i + j) & 15)
                f[j] = slew(f[j], target, step) if on else target
            acc += f[0]
        return acc

    @njit(cache=False)
    def gripped(reps: int, rp: Any, safe: np.ndarray, on: bool) -> float:
        acc = 0.0
        for i in range(reps):
            w = 0.054 - 1e-4 * (i & 63)
            acc += grip_guard(rp, safe, w, float(i & 1)) if on else w
        return acc

    rp = ReflexParams(finger_max=60.0, wrist_max=60.0, width_max=0.08, timeout=0.15)
    out = {}
    for name, run in (("slew", lambda on: slewed(reps, 0.2, on)),
                      ("grip", lambda on: gripped(reps, rp, safety_state(), on))):
        run(True), run(False)  # compiled first
        times = []
        for _ in range(5):
            t = time.perf_counter_ns()
            run(True)
            t1 = time.perf_counter_ns()
            run(False)
            times.append(((t1 - t) - (time.perf_counter_ns() - t1)) / reps)
        out[name] = float(np.median(times))
    return out


def _per_frame(sc: Any, reps: int = 20000, rounds: int = 7) -> dict[str, float]:
    """The link threads' work per frame [us], the median of ``rounds`` interleaved rounds: a
    command frame checked by the robot side's guard into its inbox against pushed there bare,
    and a frame tagged against not."""
    op, robot = pair(LiveOperatorSide(sc, 2), LiveRobotSide(sc, 2), SESSION)
    tagger = Tagger(b"\x07" * 32)
    guard = RobotGuard(robot, tagger, lambda _b: None, sc.link_timeout)
    guard.session = SESSION
    cmd = op.tick(0, 0.0, [], wall=0.0)
    assert cmd is not None
    sealed = tagger.seal(cmd)
    pc = time.perf_counter_ns
    res: dict[str, list[float]] = {"guard": [], "push": [], "seal": []}
    for _ in range(rounds):
        t = pc()
        for _ in range(reps):
            guard.on_frame(0.0, sealed)
        res["guard"].append((pc() - t) / reps * 1e-3)
        t = pc()
        for _ in range(reps):
            robot.inbox.push(0.0, cmd)
        res["push"].append((pc() - t) / reps * 1e-3)
        t = pc()
        for _ in range(reps):
            tagger.seal(cmd)
        res["seal"].append((pc() - t) / reps * 1e-3)
    return {k: float(np.median(v)) for k, v in res.items()}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ticks", type=int, default=20000)
    ap.add_argument("--json", type=Path)
    args = ap.parse_args()
    sc = load_scenario("live")  # a record of its 40 s: room for --ticks up to 40000
    warm_up(sc)
    n = min(args.ticks, sc.n_ticks)
    skip = n // 10
    runs = {}
    for secured in (False, True) * 3:  # interleaved, so a drift hits both alike
        r = _run(sc, n, secured)
        for side, t in r.items():
            runs.setdefault((side, secured), []).append(t[skip:])
    out: dict[str, Any] = {"ticks": n}
    for side in ("robot", "operator"):
        w = np.concatenate(runs[(side, True)])
        wo = np.concatenate(runs[(side, False)])
        out[side] = {"with_p50_us": float(np.median(w)), "with_p99_us": float(np.percentile(w, 99)),
                     "without_p50_us": float(np.median(wo)),
                     "without_p99_us": float(np.percentile(wo, 99)),
                     "added_p50_us": float(np.median(w) - np.median(wo))}
        o = out[side]
        print(f"{side:8s} with {o['with_p50_us']:6.2f} us p50, {o['with_p99_us']:6.2f} p99 | "
              f"without {o['without_p50_us']:6.2f} p50, {o['without_p99_us']:6.2f} p99 | "
              f"added {o['added_p50_us']:+.2f} us per tick at the median (target <= 10)")
    out["field_check_ns"] = _check_cost(sc)
    print(f"the compiled field check on a command frame: {out['field_check_ns']:.0f} ns")
    rules = _safety_cost(sc)
    out["safety_rules_ns"] = rules
    print(f"per tick, the operator side's slew limit on four forces: {rules['slew']:.0f} ns; the "
          f"robot side's grip rule: {rules['grip']:.0f} ns (each against the same loop without it)")
    f = _per_frame(sc)
    per = 1.0 / max(1, int(round(1.0 / (sc.estimation.packet_rate * sc.dt))))  # params/tick
    check = out["field_check_ns"] * 1e-3
    verify = f["guard"] - f["push"]
    out["per_frame_us"] = {"verify_and_session_minus_bare_push": verify, "tag": f["seal"],
                           "guard": f["guard"], "bare_push": f["push"]}
    out["added_per_tick_us"] = {"robot": verify + check + per * f["seal"],
                                "operator": f["seal"] + per * (verify + check)}
    print(f"per frame: checking the tag and session {verify:.2f} us more than a bare push "
          f"({f['guard']:.2f} against {f['push']:.2f}), tagging {f['seal']:.2f} us")
    for side, v in out["added_per_tick_us"].items():
        print(f"{side:8s} added per tick from the per-frame costs: {v:.2f} us (target <= 10)")
    if args.json:
        args.json.write_text(json.dumps(out, indent=2) + "\n", encoding="utf-8")


if __name__ == "__main__":
    main()
