"""The estimator study runs end to end (quick: three cases, two seeds) and its figures hold the
claims the docs make of it."""

from __future__ import annotations

import json

import pytest

from mmtele.cli import main


@pytest.fixture(scope="module")
def study(tmp_path_factory: pytest.TempPathFactory) -> dict:
    out = tmp_path_factory.mktemp("study")
    assert main(["study", "estimators", "--quick", "--seeds", "3", "--quiet", "--out",
                 str(out)]) == 0
    assert (out / "report.html").is_file() and (out / "convergence_squeeze.png").is_file()
    return json.loads((out / "study.json").read_text())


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
