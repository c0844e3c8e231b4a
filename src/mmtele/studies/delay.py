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

import math
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from mmtele.analysis.meaningful import NOT_MEANINGFUL
from mmtele.analysis.teleop import E_BOUND, teleop_metrics
from mmtele.analysis.timeseries import write_metrics
from mmtele.backends.registry import robot_kind
from mmtele.scenario import Scenario, load_scenario
from mmtele.simulation import simulate
from mmtele.studies import Where, run_study_spec, shipped_spec
from mmtele.studies.delay_attribution import OBJECTS, part_rtts
from mmtele.sweeps.spec import SweepSpec, spec_from_dict

ARCHS = ("mmt", "dfr", "wave", "tdpa")
CONDITIONS = {
    "clean": {"loss": 0.0, "jitter_fraction": 0.0},
    "impaired": {"loss": 0.05, "jitter_fraction": 0.2},
    "relaxing": {"loss": 0.0, "jitter_fraction": 0.0},
    "relaxing-select": {"loss": 0.0, "jitter_fraction": 0.0},
    "mujoco": {"loss": 0.0, "jitter_fraction": 0.0},
}
"""The spec's parts and the link each sets (checked against it in the tests): the thesis block
over a clean and an impaired link; the relaxing block, with MMT's contact class Hunt-Crossley
and, beside it, chosen by evidence; a flexcomp block on the MuJoCo Panda."""
ENGINE_PARTS = ("mujoco",)
"""The parts that need an extra (the mujoco one), left out of ``--quick``."""
T_FROM = 10.0  # transparency window start [s]
LATE_KEYS = ("grip_error_pct", "hand_error_pct", "grip_error_meas_pct", "hand_error_meas_pct")
"""The errors also taken over the run's second half (``second_half``), where a model the
operator side approaches at its bounded rate has arrived."""
QUICK_RTT_MS = (0, 200, 2000)


def case_task(sc: Scenario, values: dict[str, Any]) -> dict[str, Any]:
    """The ``delay.case`` task: one run's teleoperation metrics and link counters."""
    r = simulate(sc).run()
    kind = robot_kind(sc)
    m = teleop_metrics(r.record, r.columns, sc, T_FROM)
    truth = reference_truth(r.record, r.columns, sc, m["object_gripped_fraction"])
    if truth is not None:
        m = teleop_metrics(r.record, r.columns, sc, T_FROM, truth)
        m["reference"] = truth  # what "the true object" is on an engine of its own
    elif kind.truth == "fitted":
        m.setdefault(NOT_MEANINGFUL, {})["grip_error_pct"] = (
            f"no batch reference: the object was in the grip for "
            f"{100 * m['object_gripped_fraction']:.0f} % of the window (a reference needs "
            f"{100 * GRIPPED:.0f} %), or its penetration spanned less than a squeeze's")
    if kind.engine is not None:  # its figures change with the engine's version
        from mmtele.sweeps.spec import engine_version

        m["engine"] = f"{kind.engine} {engine_version(kind.engine)}"
    late = teleop_metrics(r.record, r.columns, sc, 0.5 * sc.duration, truth)
    m["second_half"] = {k: late[k] for k in LATE_KEYS}  # after the estimators' transients
    m["update_energy_J"] = r.counters["update_energy_J"] if sc.operator_side.architecture == "mmt" \
        else None
    m["commands_dropped"] = r.counters["commands_dropped"]
    m["params_refused"] = r.counters["params_refused"]  # by reason
    m["final"] = final_estimates(r.record, r.columns)
    m["safety"] = r.counters["safety"]  # the same robot-side safety for every architecture
    m["wall_s"] = r.wall_s
    m["rtt_ms"] = 1e3 * (sc.channel.forward.delay + sc.channel.backward.delay)
    return m


FINAL = ("K_hat", "B_hat", "n_hat", "K_std_hat", "k_relax_hat", "tau_relax_hat", "m_x_hat",
         "model_hat", "flex_flags_hat")
"""The robot side's estimates kept at the run's end (``final``): what MMT's model ended as."""


def final_estimates(record: Any, columns: tuple[str, ...]) -> dict[str, float | None]:
    """The last finite value of each of :data:`FINAL` (None: never finite)."""
    out: dict[str, float | None] = {}
    for name in FINAL:
        v = record[:, columns.index(name)]
        fin = np.flatnonzero(np.isfinite(v))
        out[name] = float(v[fin[-1]]) if fin.size else None
    return out


GRIPPED = 0.9
"""The share of the window an engine's object must be in the grip for its batch reference to
stand for it (:func:`reference_truth`)."""


def reference_truth(record: Any, columns: tuple[str, ...], sc: Scenario,
                    gripped: float) -> dict[str, Any] | None:
    """On an engine whose object is not one of mmtele's models (MuJoCo's flexcomp), the
    Hunt-Crossley reference fitted in batch to its true finger force over the transparency
    window (:func:`mmtele.analysis.reference_fit.fit_reference`): the best any Hunt-Crossley
    model does on it, which the rendered force is judged against at the device's state. Its
    residual is the model class's own part of the error, which no estimator and no delay
    changes. None on mmtele's own plant (its parameters are the truth), and where the object
    was in the grip for less than :data:`GRIPPED` of the window (``gripped``): a fit to a
    dropped object's few contacts stands for nothing."""
    from mmtele.analysis.claims import BY_ID
    from mmtele.analysis.reference_fit import fit_reference
    from mmtele.analysis.source import ArraySource

    if robot_kind(sc).truth != "fitted" or not gripped >= GRIPPED:
        return None
    src = ArraySource(record, tuple(columns))
    if penetration_span_mm(src, sc) < BY_ID["grip_squeezed"].yes:
        return None  # a held grip determines no K and n: its fit ran n to 72 once
    ref = fit_reference(src, sc.object.width, sc.dt, (T_FROM, sc.duration))
    return {k: ref[k] for k in ("K", "B", "n", "rms_N", "explained_pct", "samples")}


def penetration_span_mm(src: Any, sc: Scenario) -> float:
    """The true penetration's 1st-to-99th-percentile span [mm] over the transparency window,
    in contact: the excitation a batch reference needs (the ``grip_squeezed`` claim's)."""
    r0, r1 = src.rows_between(T_FROM, sc.duration)
    blk = np.concatenate(list(src.blocks(("w_true", "F1_true"), r0, r1)) or [np.zeros((0, 2))])
    x = 0.5 * (sc.object.width - blk[:, 0][blk[:, 1] > 0.1])
    x = x[np.isfinite(x)]
    return float(1e3 * np.ptp(np.percentile(x, [1.0, 99.0]))) if x.size else 0.0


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
        data["parts"] = [p for p in data["parts"] if p["name"] not in ENGINE_PARTS]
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
    if not quick:  # the MuJoCo part's extra, named before a run starts
        from mmtele.extras import require

        require("mujoco", "mmtele study delay's mujoco part (--quick leaves it out)")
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
    from mmtele.studies.delay_attribution import attribution

    results["attribution"] = attribution(results)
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


def _cell(v: dict[str, Any], grip: str, hand: str) -> str:
    def f(x: Any) -> str:
        return "-" if not isinstance(x, int | float) or not math.isfinite(x) else f"{x:.1f}"

    return f"{f(v.get(grip))}/{f(v.get(hand))}{'' if v['stable'] else '*'}"


def summary_lines(results: dict[str, Any]) -> list[str]:
    """The headline tables for the terminal, per part: grip / hand error [%] against the true
    object at the device's state (where the engine has one), then against what the robot
    measured, per round trip; * where unstable."""
    lines = []
    for cond, archs in results["sweep"].items():
        rtts = part_rtts(archs)
        for grip, hand, against in (("grip_error_pct", "hand_error_pct", "the true object"),
                                    ("grip_error_meas_pct", "hand_error_meas_pct",
                                     "the robot's measured force")):
            cells = {a: [_cell(rows[r], grip, hand) for r in rtts] for a, rows in archs.items()}
            if all(c.startswith("-/-") for cs in cells.values() for c in cs):
                continue  # no true object at the device's state on this engine
            lines.append(f"{cond}: grip % / hand % against {against} (* unstable), by round "
                         "trip [ms]")
            lines.append(f"{'':6s}" + "".join(f"{r:>14s}" for r in rtts))
            for arch, cs in cells.items():
                lines.append(f"{arch:6s}" + "".join(f"{c:>14s}" for c in cs))
    return lines


__all__ = ["ARCHS", "CONDITIONS", "ENGINE_PARTS", "OBJECTS", "case_task", "first_unstable",
           "part_rtts", "run_case", "run_study", "study_spec", "summary_lines"]
