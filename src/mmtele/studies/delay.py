"""The delay study (``mmtele study delay``): every architecture on the same closed loop, swept over
the round-trip delay, with and without jitter and loss.

Each run is the ``teleop`` scenario (a hand squeezes and carries the block through the device) with
the architecture and the link set: the round trip split evenly over both directions; the impaired
condition adds 5 % independent loss and a jitter of 20 % of the one-way delay (standard
deviation) each way. Metrics per run come from :func:`mmtele.analysis.teleop.teleop_metrics`:
stability by the passivity observers, transparency against the true object at the device's
state from 10 s on (after the estimators' first convergence), the worst force jump, and the energy
of MMT's model updates.

The study is the sweep spec ``studies/specs/delay.yaml`` (a part per condition, the
architectures crossed with the delays): its runs go to Dask together (a local cluster, or
``--scheduler``), each computing :func:`case_task` on its worker, and the report is written from
their records. Running it again into the same folder resumes.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from mmtele.analysis.teleop import E_BOUND, teleop_metrics
from mmtele.analysis.timeseries import write_metrics
from mmtele.scenario import Scenario, load_scenario
from mmtele.simulation import build
from mmtele.studies import Where, run_study_spec, shipped_spec
from mmtele.sweeps.spec import SweepSpec, spec_from_dict

ARCHS = ("mmt", "dfr", "wave", "tdpa")
CONDITIONS = {
    "clean": {"loss": 0.0, "jitter_fraction": 0.0},
    "impaired": {"loss": 0.05, "jitter_fraction": 0.2},
}
"""The link conditions, as the spec's parts set them (checked against it in the tests)."""
T_FROM = 10.0  # transparency window start [s]
QUICK_RTT_MS = (0, 200, 2000)


def case_task(sc: Scenario, values: dict[str, Any]) -> dict[str, Any]:
    """The ``delay.case`` task: one run's teleoperation metrics and link counters."""
    r = build(sc).run()
    m = teleop_metrics(r.record, r.columns, sc, T_FROM)
    m["update_energy_J"] = r.counters["update_energy_J"] if sc.operator_side.architecture == "mmt" \
        else None
    m["commands_dropped"] = r.counters["commands_dropped"]
    m["wall_s"] = r.wall_s
    m["rtt_ms"] = 1e3 * (sc.channel.forward.delay + sc.channel.backward.delay)
    return m


def run_case(arch: str, rtt_ms: float, loss: float, jitter_fraction: float,
             extra: list[str] | None = None) -> dict[str, Any]:
    """One run of the study, here; its teleoperation metrics and link counters."""
    one_way = 0.5 * rtt_ms
    link = (f"{{delay: {one_way} ms, jitter: {jitter_fraction * one_way} ms, loss: {loss}}}")
    sc = load_scenario("teleop", [f"operator_side.architecture={arch}", f"channel.forward={link}",
                                  f"channel.backward={link}", *(extra or [])])
    return case_task(sc, {})


def study_spec(quick: bool = False) -> SweepSpec:
    """The shipped spec (``quick``: the round trips of :data:`QUICK_RTT_MS` alone)."""
    data = shipped_spec("delay")
    if quick:
        for part in data["parts"]:
            z = part["zip"][0]
            rtts = [2.0 * _ms(v) for v in z["channel.forward.delay"]]
            keep = [i for i, r in enumerate(rtts) if round(r) in QUICK_RTT_MS]
            part["zip"] = [{k: [v[i] for i in keep] for k, v in z.items()}]
    return spec_from_dict(data, "study delay")


def _ms(v: Any) -> float:
    from mmtele.sweeps.table import si_value

    si = si_value(v)
    assert si is not None
    return 1e3 * si


def first_unstable(rows: dict[str, Any]) -> float | None:
    """The smallest round trip [ms] at which a run of the sweep is unstable (None: none)."""
    for rtt in sorted(rows, key=float):
        if not rows[rtt]["stable"]:
            return float(rtt)
    return None


def run_study(out_dir: Path, progress: Callable[[str], None] | None = None, report: bool = True,
              quick: bool = False, where: Where | None = None) -> dict[str, Any]:
    """Run the sweep into ``out_dir`` on Dask (``where``: a local cluster by default); returns
    its results (also ``study.json``)."""
    t0 = time.perf_counter()
    done, info = run_study_spec(study_spec(quick), out_dir, progress, where)
    sweep: dict[str, dict[str, dict[str, Any]]] = {}
    conditions: dict[str, dict[str, float]] = {}
    rtts: set[float] = set()
    for run, m in done:
        cond, arch = run.values["part"], run.values["operator_side.architecture"]
        sc = run.scenario["channel"]["forward"]
        conditions.setdefault(cond, {"loss": sc["loss"], "jitter_fraction": 0.0})
        if sc["delay"] > 0:
            conditions[cond]["jitter_fraction"] = round(sc["jitter"] / sc["delay"], 6)
        rtt = round(m["rtt_ms"], 6)
        rtts.add(rtt)
        sweep.setdefault(cond, {}).setdefault(arch, {})[_label(rtt)] = m
    rtt_list = sorted(rtts)
    for archs in sweep.values():
        for arch, rows in archs.items():
            archs[arch] = {_label(r): rows[_label(r)] for r in rtt_list if _label(r) in rows}
    results: dict[str, Any] = {
        "rtt_ms": [int(r) if float(r).is_integer() else r for r in rtt_list],
        "conditions": conditions,
        "energy_bound_J": E_BOUND,
        "transparency_from_s": T_FROM,
        "sweep": sweep,
        "first_unstable_rtt_ms": {cond: {arch: first_unstable(rows)
                                         for arch, rows in archs.items()}
                                  for cond, archs in sweep.items()},
    }
    results["wall_s"] = time.perf_counter() - t0  # this invocation's
    results["runs"] = info
    write_metrics(out_dir / "study.json", results)
    if report:
        from mmtele.studies.delay_report import write_delay_report

        write_delay_report(out_dir, results)
    return results


def _label(rtt: float) -> str:
    """A round trip's key in the results (``"200"``, as before: whole milliseconds)."""
    return str(int(rtt)) if float(rtt).is_integer() else str(rtt)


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


__all__ = ["ARCHS", "CONDITIONS", "case_task", "first_unstable", "run_case", "run_study",
           "study_spec", "summary_lines"]
