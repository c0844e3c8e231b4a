"""The thesis's findings, reproduced by the shipped scenarios with the thesis's estimators.

These are the acceptance figures of the baseline: each full 150 s run takes well under a second.
``paper`` runs the thesis's estimators beside mmtele's; here they run in front.
"""

from __future__ import annotations

import math
from typing import Any

import pytest

from mmtele.analysis.summary import THESIS, compute_metrics
from mmtele.scenario import load_scenario
from mmtele.simulation import build

THESIS_FRONT = ("estimation.flexible={method: thesis}",
                "estimation.inertial={method: thesis, m0: 305 g}")
"""The thesis's estimators in front, as ``paper`` runs them beside (the same to the bit,
tests/test_beside.py)."""


def _metrics(name: str, *overrides: str) -> dict[str, Any]:
    sc = load_scenario(name, [*THESIS_FRONT, *overrides])
    r = build(sc).run()
    return compute_metrics(r.record, r.columns, sc, r.counters)


@pytest.fixture(scope="module")
def paper() -> dict[str, Any]:
    return _metrics("paper")


def test_inertial_error_is_small_fast_and_large_slow_within_a_factor_2(paper: dict) -> None:
    h = paper["headline"]
    fast, slow = THESIS["inertial_error_fast_pct"], THESIS["inertial_error_slow_pct"]
    assert fast / 2 <= h["inertial_error_fast_pct"] <= 2 * fast
    assert slow / 2 <= h["inertial_error_slow_pct"] <= 2 * slow
    assert h["inertial_error_slow_pct"] > 5 * h["inertial_error_fast_pct"]


@pytest.mark.parametrize("seed", [2, 3])
def test_inertial_findings_hold_for_other_seeds(seed: int) -> None:
    h = _metrics("paper", f"seed={seed}")["headline"]
    assert 1.05 <= h["inertial_error_fast_pct"] <= 4.2
    assert 10.2 <= h["inertial_error_slow_pct"] <= 40.8


def test_flexible_parameters_do_not_settle_with_a_held_grip(paper: dict) -> None:
    flex = paper["flexible"]
    for p in ("K", "n"):
        assert math.isnan(flex[f"{p}_convergence_s"])  # never within 5 % of the truth to the end
    lo, hi = flex["slow"]["K_range"]
    assert hi / max(lo, 1e-300) > 10.0  # K wanders over more than a decade
    n_lo, n_hi = flex["slow"]["n_range"]
    assert n_hi - n_lo > 0.5
    assert abs(flex["slow"]["K_error_pct"]["mean_abs"]) > 50.0


def test_squeezing_makes_K_and_n_identifiable() -> None:
    flex = _metrics("paper-squeeze")["flexible"]
    assert flex["K_final"] == pytest.approx(8.0e4, rel=0.05)
    assert flex["n_final"] == pytest.approx(1.5, rel=0.02)
    assert flex["slow"]["K_error_pct"]["mean_abs"] < 2.0
    assert flex["slow"]["n_error_pct"]["mean_abs"] < 1.0


def test_rigid_object_fails_at_low_frequency_too(paper: dict) -> None:
    rigid = _metrics("paper-rigid")["headline"]
    assert rigid["inertial_error_slow_pct"] == pytest.approx(
        paper["headline"]["inertial_error_slow_pct"], rel=0.2)
    assert rigid["inertial_error_slow_pct"] > 5 * rigid["inertial_error_fast_pct"]


def test_only_the_right_contact_model_is_flagged_identifiable_while_squeezed() -> None:
    # Gauss-Newton fits the simulator's Hunt-Crossley contact, and so does the double stage
    # since its second stage holds at the data's noise (it ended 53 % off in 60 s before);
    # Kelvin-Voigt cannot (its K ends 94 % off): the information rule alone flagged it
    # identifiable 99 % of the run. Its k moves +-2 % with the squeeze's phase and is within the
    # 1 % settled floor of its average for some 40 % of the run (5 % before the noise came from
    # the data): flagged far less than Gauss-Newton, not never (docs/estimation.md)
    ms = {m: _metrics("paper-squeeze", "duration=60", f"estimation.flexible.method={m}")
          ["flexible"] for m in ("gauss_newton", "kelvin_voigt", "double_stage")}
    frac = {m: f["identifiable_fraction"] for m, f in ms.items()}
    assert frac["gauss_newton"]["K"] > 0.75 and frac["gauss_newton"]["n"] > 0.75  # from 0 s
    assert frac["kelvin_voigt"]["K"] < frac["gauss_newton"]["K"] - 0.3
    assert abs(ms["double_stage"]["K_final_error_pct"]) < 1.0 and frac["double_stage"]["K"] > 0.5
