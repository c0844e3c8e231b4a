"""A test that tries to make the prose lie: runs built to contradict a sentence written from the
scenario, and every generated sentence checked against the metric it rests on.

Cases (each a real simulated run, 12 s on mmtele's own plant, analysed as ``mmtele run`` does):

- ``squeezed_as_held``: the operator squeezes, but the report is written under the held-grip
  scenario ``short`` (as a squeezed recording replayed under ``paper``);
- ``held_as_squeezed``: the grip is held, the report is written under a squeezing scenario;
- ``no_bands``: one window ``all``, so the thesis's per-band figures do not apply;
- ``no_truth``: the simulator's truth columns removed, as in a replay of a rig's recording;
- ``no_operator``: the operator side's columns removed as well, as in a replay's record;
- ``missed_reference``: a squeezed run whose final K and n are set far from their truth and n at
  its bound for the whole run, as on MuJoCo's flexcomp.

The checker reads each text (the report's explanation, the beside section, the console's
summary) and, for every phrase that states a finding, asserts the metric behind it.
"""

from __future__ import annotations

import copy
import re
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from mmtele.analysis.beside_report import beside_section
from mmtele.analysis.claims import CLAIMS, conclude, finding, windows
from mmtele.analysis.console import summary_table
from mmtele.analysis.report import _explanation
from mmtele.analysis.summary import compute_metrics
from mmtele.scenario import Scenario, load_scenario
from mmtele.simulation import build
from percentages import unmarked  # the suite's helper, as journals is for the live tests

DATA = Path(__file__).resolve().parent / "data"

SQUEEZE = ("operator.grip=[{start: 1 s, duration: 11 s, frequency: 0.5 Hz, amplitude: 2 mm}]",)
ROBUST = ("estimation.flexible.method=gauss_newton", "estimation.inertial.method=mass_bias",
          "estimation.beside=null")


THESIS_FRONT = ("estimation.flexible={method: thesis}",
                "estimation.inertial={method: thesis, m0: 305 g}", "estimation.beside=null")
"""The thesis's estimators in front, where the old templates wrote most of their sentences."""


def _run(*overrides: str) -> tuple[Scenario, Any]:
    sc = load_scenario(DATA / "short.yaml", [*THESIS_FRONT, *overrides])
    return sc, build(sc).run()


def _metrics(sc: Scenario, r: Any, drop_truth: bool = False,
             drop_operator: bool = False) -> dict[str, Any]:
    rec, cols = r.record, r.columns
    drop = (("_true",) if drop_truth else ()) + (("_render", "_rx", "_dev", "_po")
                                                  if drop_operator else ())
    if drop:
        rec = rec.copy()
        for i, c in enumerate(cols):
            if c.endswith(drop):
                rec[:, i] = np.nan
    return compute_metrics(rec, cols, sc, r.counters)


@pytest.fixture(scope="module")
def cases() -> dict[str, tuple[Scenario, dict[str, Any]]]:
    held_sc, held = _run()
    sq_sc, sq = _run(*SQUEEZE)
    rob_sc, rob = _run(*SQUEEZE, *ROBUST)
    nb_sc = load_scenario(DATA / "short.yaml", [*THESIS_FRONT, "analysis.inertial_windows={}",
                                                "analysis.flexible_windows={}"])
    out = {
        # the squeezed record analysed under the held scenario, and the other way round
        "squeezed_as_held": (held_sc, _metrics(sq_sc, sq)),
        "held_as_squeezed": (sq_sc, _metrics(held_sc, held)),
        "no_bands": (nb_sc, _metrics(nb_sc, held)),
        "no_truth": (held_sc, _metrics(held_sc, held, drop_truth=True)),
        # a replay: the robot side's columns only, as mmtele replay writes them
        "no_operator": (held_sc, _metrics(held_sc, held, drop_truth=True, drop_operator=True)),
    }
    missed = _metrics(rob_sc, rob)
    f = missed["flexible"]
    f["K_final"], f["n_final"] = 2.0 * f["K_final"], 1.004
    for p in ("K", "n"):
        f[f"{p}_final_error_pct"] = 100.0 * (f[f"{p}_final"] - missed["truth_final"][p]) / abs(
            missed["truth_final"][p])
        f[f"{p}_convergence_s"] = float("nan")
    f["n_at_bound_fraction"] = 1.0
    f["n_range"] = [1.0, 2.5]
    out["missed_reference"] = (rob_sc, missed)
    return {k: (sc, conclude(sc, copy.deepcopy(m))) for k, (sc, m) in out.items()}


def _texts(sc: Scenario, m: dict[str, Any]) -> str:
    parts = [_explanation(sc, m), summary_table(m)]
    if "beside" in m and sc.beside() is not None:
        parts.append(beside_section(sc, m))
    return re.sub(r"\s+", " ", re.sub(r"<[^>]+>", " ", "\n".join(parts)))


def _excitation(m: dict[str, Any]) -> float:
    return float(m["flexible"]["penetration_excitation_mm"])


def _check(sc: Scenario, m: dict[str, Any]) -> list[str]:
    """Every phrase that states a finding, against its metric; returns the lies found."""
    text = _texts(sc, m)
    lies = []
    ex = _excitation(m)
    if re.search(r"grip (was )?held|grip held", text) and not ex < 0.05:
        lies.append(f"says the grip was held, penetration excitation {ex:.3g} mm")
    if re.search(r"grip (was )?squeezed|operator squeezes", text) and not ex >= 0.5:
        lies.append(f"says the grip was squeezed, penetration excitation {ex:.3g} mm")
    if re.search(r"\bwander", text) and not ex < 0.05:
        lies.append(f"says K, B, n wander with the grip held, excitation {ex:.3g} mm")
    if re.search(r"near the truth|near the reference|near it\b", text):
        for p in ("K", "n"):
            e = m["flexible"].get(f"{p}_final_error_pct")
            if e is None or not abs(e) <= 5.0:
                said = re.search(rf"Final {p} = \S+ lies [^.]*: near it", text)
                if said or re.search(r"near the truth|near the reference", text):
                    lies.append(f"says {p} is near its truth, error {e}")
    for w in windows(m, "inertial.x"):
        sec = m["inertial"]["x"][w]
        if "closer to the true force" in text and "not closer" not in text:
            vt, vm = sec["mean_error_vs_true_pct"], sec["mean_error_vs_measured_pct"]
            if vt is None or not vt < vm:
                lies.append(f"says closer to the true force in {w}: {vt} vs {vm}")
    if "neither contact model follows" in text:
        for w in windows(m, "flexible"):
            if not finding(m, "follows", section="flexible", window=w).no:
                lies.append(f"says no contact model follows in {w}")
    thesis_figures = ("20.4 %", "18.0 %", "10.56 s")
    if any(t in summary_table(m) for t in thesis_figures) and not _is_thesis(sc, m):
        lies.append("prints the thesis's figures for a run they do not apply to")
    if "no fast and slow bands" in text and {"fast", "slow"} <= set(windows(m, "flexible")):
        lies.append("says the run has no bands while it has them")
    return lies


def _is_thesis(sc: Scenario, m: dict[str, Any]) -> bool:
    return (bool(m.get("has_truth", True)) and {"fast", "slow"} <= set(sc.windows("flexible"))
            and {"fast", "slow"} <= set(sc.windows("inertial")))


@pytest.mark.parametrize("case", ["squeezed_as_held", "held_as_squeezed", "no_bands", "no_truth",
                                  "no_operator", "missed_reference"])
def test_no_generated_sentence_contradicts_its_metric(cases: dict, case: str) -> None:
    sc, m = cases[case]
    assert _check(sc, m) == []


def test_the_cases_do_contradict_the_scenario(cases: dict) -> None:
    """The runs are what their names say: else the test above proves nothing."""
    assert _excitation(cases["squeezed_as_held"][1]) > 1.0
    assert not cases["squeezed_as_held"][0].operator.grip
    assert _excitation(cases["held_as_squeezed"][1]) < 0.05
    assert cases["held_as_squeezed"][0].operator.grip
    assert not cases["no_truth"][1]["has_truth"]


def test_every_claim_in_metrics_names_its_metric_and_threshold(cases: dict) -> None:
    ids = {c.id for c in CLAIMS}
    for _, m in cases.values():
        for c in m["claims"]:
            assert c["claim"] in ids and c["metric"] and c["verdict"] in (
                "yes", "no", "borderline", "unknown")
            if c["verdict"] != "unknown" and c["claim"] != "converged":  # never: no time
                assert isinstance(c["value"], float)


def test_a_missed_reference_warns_and_is_not_called_near(cases: dict) -> None:
    sc, m = cases["missed_reference"]
    codes = {w["code"] for w in m["warnings"]}
    assert {"far_from_truth", "at_bound", "not_converged"} <= codes
    text = _texts(sc, m)
    assert "near the truth" not in text and ": near it" not in text.split("Final B")[0]
    from mmtele.analysis.report import warnings_section

    assert "at_bound" in warnings_section(m)


def test_the_thesis_figures_stay_off_runs_they_do_not_apply_to(cases: dict) -> None:
    assert "thesis" not in cases["no_bands"][1]
    assert "thesis" not in cases["no_truth"][1]
    assert "thesis" in cases["squeezed_as_held"][1]


def test_no_percentage_beyond_1000_without_a_marker(cases: dict) -> None:
    for name, (_, m) in cases.items():
        assert unmarked(m, name) == []



def test_a_record_without_the_operator_side_says_nothing_of_what_was_felt(cases: dict) -> None:
    sc, m = cases["no_operator"]
    assert m["felt"] == {"operator_side_recorded": False}
    assert "felt_nothing" not in {w["code"] for w in m["warnings"]}
    text = _texts(sc, m)
    assert "no operator side" in text and "felt no finger force" not in text
