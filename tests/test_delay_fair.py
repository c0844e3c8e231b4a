"""The delay study compares the architectures fairly and says only what its runs show: the same
robot-side safety for every architecture, the engine the scenario names, the relaxing object's
own truth, errors against a force at noise level marked not meaningful, and the split of each
error into its zero-delay part and the delay's written from the runs' figures."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mmtele.errors import ScenarioError
from mmtele.scenario import load_scenario
from mmtele.simulation import simulate

RELAX = "object.contact.relax=[{k: 3000 N/m, tau: 2 s}]"


def test_a_baseline_meets_the_robot_sides_reflexes_as_mmt_does() -> None:
    """Direct force reflection at 200 ms round trip squeezes the block until the finger-force
    reflex trips (it ran without the robot side's safety before, and its grip was free to go
    past the limit); the reflex opens the grip, so the object never bears much past it."""
    from mmtele.studies.delay import run_case

    m = run_case("dfr", 200.0, 0.0, 0.0)
    sc = load_scenario("teleop")
    assert m["safety"]["reflex"] == "finger_force"
    assert m["safety"]["stopped_ticks"] > 0
    assert m["object_force_max_N"] <= sc.safety.finger_force_max * 1.05
    mmt = run_case("mmt", 200.0, 0.0, 0.0)
    assert mmt["safety"]["reflex"] == "none" and mmt["stable"]


def test_a_study_task_runs_the_engine_its_backend_names() -> None:
    """``simulate`` runs MuJoCo for a MuJoCo scenario (a study's task used mmtele's own plant
    under MuJoCo's name before) and refuses a backend that is not a simulation in one line."""
    pytest.importorskip("mujoco")
    sc = load_scenario("teleop", ["robot.backend=mujoco", "duration=1"])
    assert type(simulate(sc)).__name__ == "MujocoSimulation"
    with pytest.raises(ScenarioError, match="robot.backend franka is not a simulation"):
        simulate(load_scenario("franka-standin"))


def test_the_study_names_the_mujoco_extra_before_a_run_starts(
        tmp_path: object, monkeypatch: pytest.MonkeyPatch) -> None:
    from pathlib import Path

    from mmtele import extras
    from mmtele.errors import MissingExtraError
    from mmtele.studies.delay import run_study

    monkeypatch.setattr(extras, "installed", lambda extra: extra != "mujoco")
    out = Path(str(tmp_path)) / "study"
    with pytest.raises(MissingExtraError, match=r"--quick leaves it out.*needs the mujoco extra"):
        run_study(out)
    assert not out.exists() or not any(out.iterdir())  # nothing ran, nothing written


def test_the_relaxing_truth_is_the_plants_own_branch() -> None:
    """:func:`branch_forces` driven by the robot's true penetration gives the plant's own branch
    force (``F1_relax_true``), so the relaxing block's truth at the device's state is the same
    model the plant runs, not an approximation of it."""
    from mmtele.analysis.teleop import branch_forces

    sc = load_scenario("teleop", [RELAX, "duration=12"])
    r = simulate(sc).run()
    x, xdot = r.col("x1_true"), r.col("x1dot_true")
    q = np.zeros(1)
    half = x.size // 2  # in two blocks, the state carried between them
    F = np.concatenate([branch_forces(x[:half], xdot[:half], sc, q),
                        branch_forces(x[half:], xdot[half:], sc, q)])
    truth = r.col("F1_relax_true")
    assert np.abs(truth).max() > 1.0  # the branch carried a force worth checking
    np.testing.assert_allclose(F, truth, atol=1e-9 * np.abs(truth).max())


def test_an_error_against_a_force_at_noise_level_is_not_meaningful() -> None:
    """With nothing in the grip the measured finger force is the sensor's noise: its RMS is the
    error's denominator, so the error is NaN with the reason, and the object counts as out of
    the grip."""
    from mmtele.analysis.meaningful import NOT_MEANINGFUL
    from mmtele.analysis.teleop import teleop_metrics

    sc = load_scenario("teleop", ["duration=12"])
    r = simulate(sc).run()
    rec = r.record.copy()
    i = r.columns.index("F1_meas")
    held = teleop_metrics(rec, r.columns, sc, 5.0)
    assert math.isfinite(held["grip_error_meas_pct"]) and held["object_gripped_fraction"] > 0.9
    rec[:, i] = np.random.default_rng(1).normal(0.0, sc.sensors.finger_force.noise, rec.shape[0])
    m = teleop_metrics(rec, r.columns, sc, 5.0)
    assert math.isnan(m["grip_error_meas_pct"]) and m["object_gripped_fraction"] == 0.0
    assert "noise" in m[NOT_MEANINGFUL]["grip_error_meas_pct"]


def _row(grip: float, hand: float, stable: bool = True, **more: object) -> dict:
    return {"grip_error_meas_pct": grip, "hand_error_meas_pct": hand, "stable": stable,
            "safety": {"reflex": "none"}, **more}


def test_the_split_is_the_runs_own_figures_and_says_nothing_of_a_missing_one() -> None:
    from mmtele.studies.delay_attribution import attribution, sentences, split

    rows = {"0": _row(2.0, 1.0), "100": _row(5.0, 1.5), "500": _row(3.0, float("nan"))}
    s = split(rows, "grip_error_meas_pct")
    assert s == {"at_zero_pct": 2.0, "worst_pct": 5.0, "worst_rtt_ms": 100.0,
                 "delay_adds_points": 3.0, "stable_everywhere": True}
    assert split({"100": _row(5.0, 1.0)}, "grip_error_meas_pct") is None  # no zero-delay run
    results = {"sweep": {
        "clean": {"mmt": rows},
        "relaxing": {"mmt": {"0": _row(6.0, 1.0, grip_error_pct=6.5,
                                       second_half={"grip_error_pct": 6.0})}},
        "relaxing-select": {"mmt": {"0": _row(3.0, 1.0, grip_error_pct=2.5,
                                              second_half={"grip_error_pct": 1.0})}},
    }}
    results["attribution"] = attribution(results)
    said = sentences(results, {"clean": "the block"})
    assert any("the block, MMT: the grip force is 2.0 % off" in x and "adds up to 3.0 points"
               in x and "(5.0 % at 100 ms)" in x for x in said), said
    cls = [x for x in said if x.startswith("The relaxing block at 0 ms")]
    assert len(cls) == 1 and "6.5 %" in cls[0] and "2.5 %" in cls[0]
    assert "accounts for 4.0 points" in cls[0] and "accounts for 5.0 points" in cls[0]
    # the hand's split at 500 ms has no figure: the split uses the delays that have one
    hand = results["attribution"]["by_part"]["clean"]["mmt"]["hand"]
    assert hand["worst_rtt_ms"] == 100.0


@pytest.mark.long
def test_the_mujoco_rows_judge_mmt_against_the_flexcomps_reference() -> None:
    """One MuJoCo row of the study: MMT at zero delay is stable; its error against the
    flexcomp's Hunt-Crossley reference and against the measured force are both stated, and the
    reference says how much of the force the class explains at best."""
    pytest.importorskip("mujoco")
    from mmtele.studies.delay import run_case

    m = run_case("mmt", 0.0, 0.0, 0.0, ["robot.backend=mujoco", "object.mujoco.count=3"])
    assert m["stable"] and m["object_gripped_fraction"] > 0.9
    assert m["reference"]["explained_pct"] > 90.0
    assert 0.0 < m["grip_error_pct"] < 20.0 and 0.0 < m["grip_error_meas_pct"] < 25.0


@pytest.mark.long
def test_the_docs_quote_the_delay_study_as_it_runs(tmp_path: object) -> None:
    """``docs/teleoperation.md`` quotes the study's tables between its markers; a fresh study
    (every part, MuJoCo's too, about 3 minutes on 2 cores) writes the same ``tables.md``."""
    pytest.importorskip("mujoco")
    from pathlib import Path

    from mmtele.studies.delay import run_study

    out = Path(str(tmp_path))
    run_study(out)
    doc = (Path(__file__).parents[1] / "docs" / "teleoperation.md").read_text(encoding="utf-8")
    begin, end = "<!-- delay-tables: begin -->\n", "<!-- delay-tables: end -->"
    quoted = doc[doc.index(begin) + len(begin):doc.index(end)].strip()
    assert quoted == (out / "tables.md").read_text(encoding="utf-8").strip()
