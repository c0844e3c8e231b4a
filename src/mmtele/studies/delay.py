"""The delay study (``mmtele study delay``): every architecture on the same closed loop, swept over
the round-trip delay, with and without jitter and loss.

Each run is the ``teleop`` scenario (a hand squeezes and carries the block through the device) with
the architecture and the link set: the round trip split evenly over both directions; the impaired
condition adds 5 % independent loss and a jitter of 20 % of the one-way delay (standard
deviation) each way. Metrics per run come from :func:`mmtele.analysis.teleop.teleop_metrics`:
stability by the passivity observers, transparency against the true object at the device's
state from 10 s on (after the estimators' first convergence), the worst force jump, and the energy
of MMT's model updates.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from mmtele.analysis.teleop import E_BOUND, teleop_metrics
from mmtele.analysis.timeseries import write_metrics
from mmtele.scenario import load_scenario
from mmtele.simulation import build

RTT_MS = (0, 10, 50, 100, 200, 500, 1000, 2000)
ARCHS = ("mmt", "dfr", "wave", "tdpa")
CONDITIONS = {
    "clean": {"loss": 0.0, "jitter_fraction": 0.0},
    "impaired": {"loss": 0.05, "jitter_fraction": 0.2},
}
T_FROM = 10.0  # transparency window start [s]
QUICK_RTT_MS = (0, 200, 2000)


def run_case(arch: str, rtt_ms: float, loss: float, jitter_fraction: float,
             extra: list[str] | None = None) -> dict[str, Any]:
    """One run of the study; its teleoperation metrics and link counters."""
    one_way = 0.5 * rtt_ms
    link = (f"{{delay: {one_way} ms, jitter: {jitter_fraction * one_way} ms, loss: {loss}}}")
    sc = load_scenario("teleop", [f"master.architecture={arch}", f"channel.forward={link}",
                                  f"channel.backward={link}", *(extra or [])])
    r = build(sc).run()
    m = teleop_metrics(r.record, r.columns, sc, T_FROM)
    m["update_energy_J"] = r.counters["update_energy_J"] if arch == "mmt" else None
    m["commands_dropped"] = r.counters["commands_dropped"]
    m["wall_s"] = r.wall_s
    return m


def first_unstable(rows: dict[str, Any]) -> float | None:
    """The smallest round trip [ms] at which a run of the sweep is unstable (None: none)."""
    for rtt in sorted(rows, key=float):
        if not rows[rtt]["stable"]:
            return float(rtt)
    return None


def run_study(out_dir: Path, progress: Callable[[str], None] | None = None, report: bool = True,
              quick: bool = False) -> dict[str, Any]:
    """Run the sweep into ``out_dir``; returns its results (also ``study.json``)."""
    say = progress or (lambda _msg: None)
    out_dir.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    rtts = QUICK_RTT_MS if quick else RTT_MS
    sweep: dict[str, dict[str, dict[str, Any]]] = {}
    total, done = len(CONDITIONS) * len(ARCHS) * len(rtts), 0
    for cond, c in CONDITIONS.items():
        sweep[cond] = {}
        for arch in ARCHS:
            rows: dict[str, Any] = {}
            for rtt in rtts:
                rows[str(rtt)] = run_case(arch, rtt, c["loss"], c["jitter_fraction"])
                done += 1
                say(f"[{done}/{total}] {cond} {arch} {rtt} ms: "
                    f"grip {rows[str(rtt)]['grip_error_pct']:.1f} %, "
                    f"hand {rows[str(rtt)]['hand_error_pct']:.1f} %, "
                    f"{'stable' if rows[str(rtt)]['stable'] else 'UNSTABLE'}")
            sweep[cond][arch] = rows
    results: dict[str, Any] = {
        "rtt_ms": list(rtts),
        "conditions": CONDITIONS,
        "energy_bound_J": E_BOUND,
        "transparency_from_s": T_FROM,
        "sweep": sweep,
        "first_unstable_rtt_ms": {cond: {arch: first_unstable(rows)
                                         for arch, rows in archs.items()}
                                  for cond, archs in sweep.items()},
    }
    results["wall_s"] = time.perf_counter() - t0
    write_metrics(out_dir / "study.json", results)
    if report:
        from mmtele.studies.delay_report import write_delay_report

        write_delay_report(out_dir, results)
    return results


def summary_lines(results: dict[str, Any]) -> list[str]:
    """The headline table for the terminal: grip / hand error [%] per delay, * where unstable."""
    lines = []
    for cond, archs in results["sweep"].items():
        lines.append(f"{cond}: grip % / hand % (* unstable) by round trip [ms]")
        lines.append(f"{'':6s}" + "".join(f"{r:>14d}" for r in results["rtt_ms"]))
        for arch, rows in archs.items():
            cells = []
            for r in results["rtt_ms"]:
                v = rows[str(r)]
                mark = "" if v["stable"] else "*"
                cells.append(f"{v['grip_error_pct']:6.1f}/{v['hand_error_pct']:5.1f}{mark:1s}")
            lines.append(f"{arch:6s}" + "".join(f"{c:>14s}" for c in cells))
    return lines


__all__ = ["ARCHS", "CONDITIONS", "RTT_MS", "first_unstable", "run_case", "run_study",
           "summary_lines"]
