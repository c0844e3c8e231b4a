"""The estimator study runs end to end (three cases, the thesis's and the recommended
estimators, three seeds) and its figures hold the claims the docs make of it; --quick is a
smaller smoke run."""

from __future__ import annotations

import json
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from mmtele.cli import main
from mmtele.studies import Where


@pytest.fixture(scope="module")
def client() -> Iterator[Any]:
    """A two-worker local Dask cluster, as ``mmtele study`` makes on this machine."""
    pytest.importorskip("distributed")
    from dask.distributed import Client, LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=None, host="127.0.0.1") as cluster, \
            Client(cluster) as c:
        yield c


@pytest.fixture(scope="module")
def study(tmp_path_factory: pytest.TempPathFactory, client: Any) -> dict:
    from mmtele.studies.estimators import QUICK_METHODS, run_study

    out = tmp_path_factory.mktemp("study")
    run_study(out, seeds=3, cases_run=("grip held", "grip squeezed", "stiffness step"),
              methods_run=QUICK_METHODS, references=True, where=Where(client=client))
    assert (out / "report.html").is_file() and (out / "convergence_squeeze.png").is_file()
    return json.loads((out / "study.json").read_text())


def test_quick_is_a_smoke_run_that_says_what_it_left_out(tmp_path: Path, client: Any) -> None:
    # the command line, on a running cluster (the fixture's) by its address
    assert main(["study", "estimators", "--quick", "--quiet", "--out", str(tmp_path),
                 "--scheduler", client.scheduler.address]) == 0
    r = json.loads((tmp_path / "study.json").read_text())
    assert set(r["cases"]) == {"grip held", "grip squeezed"} and r["efficiency"] == {}
    page = (tmp_path / "report.html").read_text()
    assert "Not run in this study (a quick one" in page  # no empty efficiency table
    assert "<th>CRLB std</th>" not in page


def test_too_few_seeds_give_no_efficiency(study: dict) -> None:
    for res in study["efficiency"].values():
        if isinstance(res, dict) and "K" in res:
            e = res["K"]["efficiency"]
            assert e is None or e != e  # not estimated: null in JSON


def test_gauss_newton_beats_the_thesis_where_it_can(study: dict) -> None:
    sq = study["cases"]["grip squeezed"]
    gn, th = sq["gauss_newton/mass_bias"], sq["thesis/thesis"]
    assert abs(gn["K_final_error_pct"]) < 2.0 and abs(gn["n_final_error_pct"]) < 2.0
    assert abs(gn["B_final_error_pct"]) < 10.0
    assert gn["flexible_model_error_pct"]["slow"] < 1.0
    assert gn["inertial_model_error_pct"]["fast"] < 2.0
    assert abs(gn["K_final_error_pct"]) < abs(th["K_final_error_pct"])


def test_held_grip_is_flagged_and_fitted(study: dict) -> None:
    held = study["cases"]["grip held"]["gauss_newton/mass_bias"]
    assert held["identifiable_fraction"]["K"] < 0.05 and held["identifiable_fraction"]["n"] < 0.05
    assert held["flexible_model_error_pct"]["slow"] < 2.0
    assert held["K_drift_last_60s_pct"] < 5.0 and held["n_drift_last_60s_pct"] < 5.0


def test_step_reconverges_within_2_s(study: dict) -> None:
    step = study["cases"]["stiffness step"]["gauss_newton/mass_bias"]
    assert step["change_0"]["K_reconvergence_s"] < 2.0


def test_references_agree_with_batch_least_squares(study: dict) -> None:
    refs = study["references"]["inertial, x axis: F = m a"]
    assert refs["mmtele_max_rel_diff"] < 1e-9
    if refs.get("padasip") is not None:
        assert refs["padasip_max_rel_diff"] < 1e-9


def test_the_shipped_specs_run_what_the_studies_say() -> None:
    from mmtele.studies import delay, estimators
    from mmtele.sweeps.spec import expand

    runs = expand(delay.study_spec())
    # two links x four architectures x eight delays; the relaxing block and MuJoCo's flexcomp
    # x four architectures x four delays; MMT choosing its class on the relaxing block x four
    assert len(runs) == 2 * 4 * 8 + 2 * 4 * 4 + 4
    assert {r.values["part"] for r in runs} == set(delay.CONDITIONS) == set(delay.OBJECTS)
    for r in runs:  # each condition's link, as the study states it
        cond = delay.CONDITIONS[r.values["part"]]
        for way in ("forward", "backward"):
            link = r.scenario["channel"][way]
            assert link["loss"] == cond["loss"]
            assert link["jitter"] == pytest.approx(cond["jitter_fraction"] * link["delay"])
    assert {round(2e3 * r.scenario["channel"]["forward"]["delay"]) for r in runs} == \
        {0, 10, 50, 100, 200, 500, 1000, 2000}
    runs = expand(estimators.study_spec(seeds=16))
    cases = [r for r in runs if r.values["part"] == "cases"]
    assert len(cases) == len(estimators.CASES) * len(estimators.METHODS) == 32
    for r in runs:  # every method starts from the same mass guess, not the truth
        if r.values["part"] in ("cases", "efficiency"):
            assert r.scenario["estimation"]["inertial"]["m0"] == 0.5
    eff = [r for r in runs if r.values["part"] == "efficiency"]
    assert sorted({r.seed for r in eff}) == list(range(1, 17))
    assert all(r.scenario["estimation"]["flexible"]["forgetting"] == 1.0 for r in eff)


def test_delay_study_quick_writes_its_report_and_resumes(tmp_path: Path, client: Any) -> None:
    from mmtele.studies import delay
    from mmtele.studies.delay import run_study

    r = run_study(tmp_path, quick=True, where=Where(client=client))
    said: list[str] = []
    again = run_study(tmp_path, quick=True, where=Where(client=client), progress=said.append)
    # 24 on the thesis block, 5 on the relaxing one (zero delay); --quick leaves MuJoCo out
    assert "0 runs done, 29 done before" in said, said  # the same study again: nothing runs
    assert json.dumps(again["sweep"]) == json.dumps(r["sweep"])
    # and its report says so, rather than a study of a second
    report = (tmp_path / "report.html").read_text()
    assert "29 of them done before" in report
    assert "What comes from the model and what from the delay" in report
    assert "mujoco" not in r["sweep"] and set(r["sweep"]["relaxing"]) == set(delay.ARCHS)
    # every architecture ran with the robot side's safety, and says what it did
    assert all("reflex" in row["safety"] for archs in r["sweep"].values()
               for rows in archs.values() for row in rows.values())
    assert again["runs"]["runs_wall_s"] == pytest.approx(r["runs"]["runs_wall_s"])
    for name in ("study.json", "report.html", "transparency_grip.png", "stability_grip.png",
                 "force_jump.png"):
        assert (tmp_path / name).is_file()
    assert r["first_unstable_rtt_ms"]["impaired"]["mmt"] is None
    assert r["first_unstable_rtt_ms"]["clean"]["dfr"] is not None
    assert r["first_unstable_rtt_ms"]["clean"]["tdpa"] is None
    assert r["first_unstable_rtt_ms"]["clean"]["wave"] is None
    mmt = r["sweep"]["impaired"]["mmt"]["200"]
    assert mmt["grip_error_pct"] <= 5.0 and mmt["hand_error_pct"] <= 10.0
