"""Benchmarks of the real-time path and the simulator, as ratios against peers in the same run.

Run with ``make bench`` (or ``python benchmarks/run.py``). Every figure is the best of several
repeats on this machine, taken in one process so that the ratios compare like with like; the
absolute microseconds vary between machines and with load, the ratios much less.

1. RLS update, three parameters, the same data for every implementation: ours called from Python
   per sample, ours inside a compiled loop, padasip's ``FilterRLS.adapt`` and a plain numpy RLS.
2. One tick of the robot side (filters and both estimators) and of the operator side (local
   models), each called from Python as a live loop would, and the streaming filter against
   ``scipy.signal.sosfilt`` called per sample.
3. The simulator on ``paper.yaml`` as a multiple of real time, compiled and, for the record of why
   it is compiled, the same code interpreted (``NUMBA_DISABLE_JIT=1``) on a short run.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
from numba import njit
from scipy import signal

from mmtele.backends.sim_device import SimDevice, sim_device_read, sim_device_write
from mmtele.channel.packets import ParamPacket
from mmtele.estimation.flexible import thesis_flexible_step, thesis_flexible_theta0
from mmtele.estimation.flexible_robust import (
    FLEX_DOUBLE_STAGE,
    FLEX_GAUSS_NEWTON,
    FLEX_KELVIN_VOIGT,
    flexible_states,
    robust_flexible_step,
)
from mmtele.estimation.inertial import mass_bias_state, mass_bias_step, thesis_inertial_step
from mmtele.estimation.info_rls import IRConfig
from mmtele.estimation.rls import rls_update
from mmtele.fastcall import Bound
from mmtele.operator.render import Render, render_step
from mmtele.operator.side import OperatorSide, operator_step
from mmtele.robot.processing import N_OUT, robot_side_tick
from mmtele.scenario import load_scenario
from mmtele.seam import N_SENSOR
from mmtele.signals.filters import sos_bank_step
from mmtele.simulation import build

REPO = Path(__file__).resolve().parents[1]


def best_of(fn: Callable[[], None], repeats: int = 5) -> float:
    """Best wall time [s] of ``repeats`` calls."""
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


@njit(cache=True)
def _rls_batch(theta, P, Phi, y, lam):  # type: ignore[no-untyped-def]
    for k in range(y.shape[0]):
        rls_update(theta, P, Phi[k], y[k], lam)


def _numpy_rls(theta, P, phi, y, lam):  # type: ignore[no-untyped-def]
    Pphi = P @ phi
    L = Pphi / (lam + phi @ Pphi)
    theta += L * (y - phi @ theta)
    P[:] = (P - np.outer(L, Pphi)) / lam


def bench_rls(n: int) -> dict[str, float]:
    import padasip as pa

    rng = np.random.default_rng(0)
    Phi = rng.standard_normal((n, 3))
    y = Phi @ np.array([1.0, -2.0, 0.5]) + 0.01 * rng.standard_normal(n)
    lam, p0 = 0.9998, 1e3
    results: dict[str, np.ndarray] = {}

    def ours() -> None:
        th, P = np.zeros(3), p0 * np.eye(3)
        for k in range(n):
            rls_update(th, P, Phi[k], y[k], lam)
        results["ours"] = th

    def ours_compiled() -> None:
        th, P = np.zeros(3), p0 * np.eye(3)
        _rls_batch(th, P, Phi, y, lam)
        results["compiled"] = th

    def padasip() -> None:
        f = pa.filters.FilterRLS(3, mu=lam, eps=1.0 / p0, w="zeros")
        for k in range(n):
            f.adapt(y[k], Phi[k])
        results["padasip"] = f.w

    def numpy_rls() -> None:
        th, P = np.zeros(3), p0 * np.eye(3)
        for k in range(n):
            _numpy_rls(th, P, Phi[k], y[k], lam)
        results["numpy"] = th

    ours_compiled()
    ours()
    times = {name: best_of(fn, 3) / n * 1e6 for name, fn in
             (("ours", ours), ("compiled", ours_compiled), ("padasip", padasip),
              ("numpy", numpy_rls))}
    for name in ("compiled", "padasip", "numpy"):
        np.testing.assert_allclose(results[name], results["ours"], rtol=1e-8, atol=1e-10)
    return times


@njit(cache=True)
def _flex_batch(method, st1, st2, c1, c2, x, xd, F):  # type: ignore[no-untyped-def]
    for k in range(x.shape[0]):
        robust_flexible_step(method, st1, st2, c1, c2, x[k], xd[k], F[k])


@njit(cache=True)
def _thesis_flex_batch(theta, P, phi, counts, x, xd, F, lam):  # type: ignore[no-untyped-def]
    for k in range(x.shape[0]):
        thesis_flexible_step(theta, P, phi, counts, x[k], xd[k], F[k], lam)


@njit(cache=True)
def _mass_batch(st, cfg, a, F, g):  # type: ignore[no-untyped-def]
    for k in range(a.shape[0]):
        mass_bias_step(st, cfg, a[k], F[k], g, 0.01)


@njit(cache=True)
def _thesis_inert_batch(m, P, counts, a, F, g, lam):  # type: ignore[no-untyped-def]
    for k in range(a.shape[0]):
        thesis_inertial_step(m, P, counts, a[k], F[k], g, lam)


def bench_estimators(n: int) -> dict[str, dict[str, float]]:
    """us per update of each estimator: called from Python, and inside a compiled loop."""
    t = np.arange(n) * 1e-3
    x = 0.003 + 0.0015 * np.sin(2 * np.pi * 0.25 * t)
    xd = 0.0015 * 2 * np.pi * 0.25 * np.cos(2 * np.pi * 0.25 * t)
    F = 8e4 * x**1.5 + 2.4e4 * x**1.5 * xd
    a = np.column_stack([np.sin(3.0 * t), np.cos(3.0 * t), np.zeros(n)])
    g = np.array([0.0, 0.0, -9.81])
    Fw = 0.305 * (a - g)
    out: dict[str, dict[str, float]] = {}
    for name, method in (("gauss_newton", FLEX_GAUSS_NEWTON), ("double_stage", FLEX_DOUBLE_STAGE),
                         ("kelvin_voigt", FLEX_KELVIN_VOIGT)):
        def fresh(method: int = method):  # type: ignore[no-untyped-def]
            st1, st2 = flexible_states(method, 5e4, 1e4, 1.3, 0.01)
            c = IRConfig(0.9998, 1e-4, 0.05, 0.0, 0.25, 0.5, 100.0)
            return st1, st2, c

        st1, st2, c = fresh()
        _flex_batch(method, st1, st2, c, c, x[:10], xd[:10], F[:10])

        def py_calls(method: int = method) -> None:
            s1, s2, cc = fresh(method)
            for k in range(n):
                robust_flexible_step(method, s1, s2, cc, cc, x[k], xd[k], F[k])

        def compiled(method: int = method) -> None:
            s1, s2, cc = fresh(method)
            _flex_batch(method, s1, s2, cc, cc, x, xd, F)

        out[f"flexible {name}"] = {"python": best_of(py_calls, 3) / n * 1e6,
                                   "compiled": best_of(compiled, 3) / n * 1e6}

    def th_py() -> None:
        th, P = thesis_flexible_theta0(), 100 * np.eye(3)
        phi, cnt = np.zeros(3), np.zeros(2, np.int64)
        for k in range(n):
            thesis_flexible_step(th, P, phi, cnt, x[k], xd[k], F[k], 0.9998)

    def th_c() -> None:
        _thesis_flex_batch(thesis_flexible_theta0(), 100 * np.eye(3), np.zeros(3),
                           np.zeros(2, np.int64), x, xd, F, 0.9998)

    th_c()
    out["flexible thesis"] = {"python": best_of(th_py, 3) / n * 1e6,
                              "compiled": best_of(th_c, 3) / n * 1e6}
    cfg = IRConfig(0.9998, 9e-4, 0.05, 0.0, np.inf, 0.5, 100.0)

    def mb_py() -> None:
        st = mass_bias_state(0.5, 0.03)
        for k in range(n):
            mass_bias_step(st, cfg, a[k], Fw[k], g, 0.01)

    def mb_c() -> None:
        _mass_batch(mass_bias_state(0.5, 0.03), cfg, a, Fw, g)

    mb_c()
    out["inertial mass_bias (3 axes)"] = {"python": best_of(mb_py, 3) / n * 1e6,
                                          "compiled": best_of(mb_c, 3) / n * 1e6}

    def ti_py() -> None:
        m, P, cnt = np.full(3, 0.5), np.ones(3), np.zeros((3, 2), np.int64)
        for k in range(n):
            thesis_inertial_step(m, P, cnt, a[k], Fw[k], g, 0.9998)

    def ti_c() -> None:
        _thesis_inert_batch(np.full(3, 0.5), np.ones(3), np.zeros((3, 2), np.int64), a, Fw, g,
                            0.9998)

    ti_c()
    out["inertial thesis (3 axes)"] = {"python": best_of(ti_py, 3) / n * 1e6,
                                       "compiled": best_of(ti_c, 3) / n * 1e6}
    return out


@njit(cache=True)
def hand_tick(k: int, op: OperatorSide, dev: SimDevice) -> None:
    """The operator side's tick with a hand (mmtele.simulation.loop), on its own."""
    sim_device_read(k, dev, op.ds)
    operator_step(op, 0.05)
    sim_device_write(k, dev, op.force)


def bench_ticks(n: int) -> dict[str, float]:
    sim = build(load_scenario("paper"))
    sim.advance(0)  # compile
    rng = np.random.default_rng(1)
    y = np.tile([13.0, 0.054, 0.45, 0.0, 0.35, 0.0, 0.0, 0.0, 0.0, 0.0, 2.99], (n, 1))
    y += 1e-3 * rng.standard_normal((n, N_SENSOR))
    out = np.zeros(N_OUT)
    rs = sim.robot_side
    robot_side_tick(0, y[0], rs.cfg, rs.gate, rs.filters, rs.est, out)

    def robot() -> None:
        for k in range(n):
            robot_side_tick(k + 1, y[k], rs.cfg, rs.gate, rs.filters, rs.est, out)

    params = np.zeros(int(ParamPacket.N_FIELDS))
    params[[ParamPacket.K, ParamPacket.B, ParamPacket.N_EXP, ParamPacket.W0]] = (
        8e4, 2.4e4, 1.5, 0.06)
    params[ParamPacket.M:ParamPacket.M + 3] = 0.305
    rend = np.zeros(int(Render.N_OUT))
    a_m = np.array([0.1, -0.2, 0.0])
    rp = sim.operator_side.rp
    u = np.zeros(13)  # a relaxing branch's strains (models.relaxing.N_GRID)
    render_step(params, True, 0.054, 0.0, a_m, rp, rend, u)

    def operator() -> None:
        for _ in range(n):
            render_step(params, True, 0.054, 0.0, a_m, rp, rend, u)

    # the operator side in closed loop, as the loop runs it with a hand: rendered parameters
    # following the packet, the proxy behind its coupling, the fade, both passivity observers and
    # the device's step; one compiled call per tick, as in the real-time loop
    hand = build(load_scenario("paper", ["operator_side.operator=hand"]))
    op, dev = hand.operator_side, hand.device
    op.params[:] = params
    op.have[0] = 1
    op.fade[0] = 1.0
    tick = Bound(hand_tick)  # resolved once, as a live side calls its tick (mmtele/fastcall.py)
    tick(0, op, dev)

    def operator_hand() -> None:
        for k in range(n):
            tick(k, op, dev)

    sos = rs.filters.sos
    x = rng.standard_normal(n)
    z = np.zeros((1, sos.shape[0], 2))
    one = np.empty(1)

    def ours_filter() -> None:
        for k in range(n):
            sos_bank_step(sos, z, x[k:k + 1], one)

    zi = np.zeros((sos.shape[0], 2))

    def scipy_filter() -> None:
        nonlocal zi
        for k in range(n):
            _, zi = signal.sosfilt(sos, x[k:k + 1], zi=zi)

    return {name: best_of(fn, 3) / n * 1e6 for name, fn in
            (("robot", robot), ("operator", operator), ("operator_hand", operator_hand),
             ("filter_ours", ours_filter),
             ("filter_sosfilt", scipy_filter))}


def bench_bag(n: int) -> dict[str, float]:
    """Encoding one topic's messages for a bag: mmtele's template encoder (a column at once) and
    rosbags building and serialising each message (us per message)."""
    from mmtele.bag.messages import TOPIC_BY_NAME, Layout, _example, typestore

    ts = typestore()
    topic = TOPIC_BY_NAME["/omega_passive_node/wrench"]
    layout = Layout(ts, topic)
    stamps = np.arange(n, dtype=np.int64) * 1_000_000
    cols = [np.linspace(0.0, 1.0, n) if c else None for c in topic.columns]

    def ours() -> None:
        layout.encode(stamps, cols).tobytes()

    def rosbags() -> None:
        for k in range(n):
            vals = [float(c[k]) if c is not None else 0.0 for c in cols]
            ts.serialize_cdr(_example(ts, topic, vals, k // 1000, (k % 1000) * 1_000_000),
                             topic.msgtype)

    return {"ours": best_of(ours, 3) / n * 1e6, "rosbags": best_of(rosbags, 1) / n * 1e6}


def bench_simulator(repeats: int) -> dict[str, float]:
    sc = load_scenario("paper")
    walls = []
    for _ in range(repeats):
        walls.append(build(sc).run().wall_s)
    wall = min(walls)
    ticks = sc.n_ticks
    code = ("import time; from mmtele.scenario import load_scenario; "
            "from mmtele.simulation import build; "
            "sc = load_scenario('paper', ['duration=3', 'operator.motion=[]', "
            "'analysis.inertial_windows={}', 'analysis.flexible_windows={}']); "
            "s = build(sc); t = time.perf_counter(); s.run(); "
            "print(time.perf_counter() - t)")
    env = dict(os.environ, NUMBA_DISABLE_JIT="1")
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                         check=True, cwd=REPO)
    interp_wall = float(out.stdout.strip().splitlines()[-1])
    return {"real_time_factor": sc.duration / wall, "us_per_tick": wall / ticks * 1e6,
            "interpreted_real_time_factor": 3.0 / interp_wall,
            "interpreted_us_per_tick": interp_wall / 3000 * 1e6}


def bench_mujoco(seconds: float, counts: tuple[int, ...]) -> dict[str, float] | None:
    """The MuJoCo backend on the paper protocol's first ``seconds`` (the grip squeezed), as a
    real-time factor per block resolution, beside the native simulator's; None without the
    mujoco extra."""
    import importlib.util

    if importlib.util.find_spec("mujoco") is None or \
            importlib.util.find_spec("gymnasium_robotics") is None:
        return None
    from mmtele.backends.mujoco_frames import choose_gl

    choose_gl()
    from mmtele.simulation.mujoco_run import MujocoSimulation

    out = {}
    for count in counts:
        sc = load_scenario("paper-squeeze", [f"duration={seconds}", "robot.backend=mujoco",
                                             "estimation.beside=null",
                                             f"object.mujoco.count={count}"])
        ms = MujocoSimulation(sc, keep=True)
        ms.general.run(10)  # the compiled steps loaded
        t0 = time.perf_counter()
        ms.general.run()
        wall = time.perf_counter() - t0
        out[f"count_{count}_real_time_factor"] = (sc.n_ticks - 10) * sc.dt / wall
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer samples (a smoke run)")
    parser.add_argument("--json", help="also write the figures to this JSON file")
    args = parser.parse_args()
    n = 2000 if args.quick else 20000
    rls = bench_rls(n)
    estimators = bench_estimators(n)
    ticks = bench_ticks(n)
    sim = bench_simulator(1 if args.quick else 3)
    bag = bench_bag(n)
    mj = bench_mujoco(1.0, (2,)) if args.quick else bench_mujoco(10.0, (2, 3))

    print("RLS update, 3 parameters, same data (us per update; ratio = padasip / this)")
    for name, label in (("ours", "mmtele rls_update, called from Python"),
                        ("compiled", "mmtele rls_update, inside a compiled loop"),
                        ("numpy", "numpy RLS (textbook, per sample)"),
                        ("padasip", "padasip FilterRLS.adapt")):
        print(f"  {label:44s}{rls[name]:9.3f} us   x{rls['padasip'] / rls[name]:7.1f}")
    print("Estimators, us per update (ratio = padasip FilterRLS, 3 parameters, / this)")
    for name, v in estimators.items():
        print(f"  {name:34s} from Python {v['python']:7.3f} us   compiled {v['compiled']:7.3f} us"
              f"   x{rls['padasip'] / v['compiled']:6.1f}")
    print("Per tick, called from Python (us)")
    print(f"  {'robot side: filters + both estimators':44s}{ticks['robot']:9.3f} us"
          f"   {ticks['robot'] / 10:6.2f} % of a 1 kHz tick")
    print(f"  {'operator side: local models + clamping':44s}{ticks['operator']:9.3f} us"
          f"   {ticks['operator'] / 10:6.2f} % of a 1 kHz tick")
    print(f"  {'operator side with a hand: proxy, coupling,':44s}")
    print(f"  {'  fade, passivity observers, device step':44s}{ticks['operator_hand']:9.3f} us"
          f"   {ticks['operator_hand'] / 10:6.2f} % of a 1 kHz tick"
          f"   x{ticks['operator_hand'] / ticks['operator']:.1f} the position-source tick")
    print(f"  {'low-pass, 1 channel, mmtele sos_bank_step':44s}{ticks['filter_ours']:9.3f} us")
    print(f"  {'low-pass, 1 channel, scipy sosfilt per sample':44s}"
          f"{ticks['filter_sosfilt']:9.3f} us   x"
          f"{ticks['filter_sosfilt'] / ticks['filter_ours']:.1f} slower")
    print("Bag recording, WrenchStamped, encoding only (us per message)")
    print(f"  {'mmtele template encoder, a column at once':44s}{bag['ours']:9.3f} us"
          f"   x{bag['rosbags'] / bag['ours']:7.1f}")
    print(f"  {'rosbags: message object + serialize_cdr':44s}{bag['rosbags']:9.3f} us")
    print("Simulator, paper.yaml (150 s at 1 kHz, all blocks, recording every signal)")
    print(f"  {'compiled (numba)':44s}{sim['us_per_tick']:9.3f} us/tick"
          f"   {sim['real_time_factor']:8.0f} x real time")
    print(f"  {'same code interpreted (NUMBA_DISABLE_JIT=1)':44s}"
          f"{sim['interpreted_us_per_tick']:9.1f} us/tick"
          f"   {sim['interpreted_real_time_factor']:8.1f} x real time")
    if mj is None:
        print("MuJoCo backend: not measured (pip install 'mmtele[mujoco]')")
    else:
        print("MuJoCo backend, paper-squeeze (Panda, hand, flexcomp; ratio = native / this)")
        for key, rtf in mj.items():
            count = int(key.split("_")[1])
            print(f"  {f'flexcomp {count}x{count}x{count}':44s}{rtf:9.2f} x real time"
                  f"   x{sim['real_time_factor'] / rtf:7.0f} slower than native")
    if args.json:
        Path(args.json).write_text(json.dumps({"rls_us": rls, "estimator_us": estimators,
                                               "tick_us": ticks, "simulator": sim,
                                               "bag_us": bag, "mujoco": mj},
                                              indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
