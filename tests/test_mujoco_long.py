"""The MuJoCo study's cases as tests (``make test-long``; a minute or two each): what
``docs/mujoco.md`` reports as met is asserted here, on the same 30 s protocol, so that a change
that loses it fails. What is reported as missed is not asserted."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

pytest.importorskip("mujoco")
pytest.importorskip("gymnasium_robotics")

from mmtele.studies.mujoco_cases import CASES  # noqa: E402

pytestmark = pytest.mark.long


def _run(label: str) -> tuple[dict[str, Any], Any]:
    from mmtele.analysis.summary import Record, compute_metrics
    from mmtele.backends.mujoco_frames import choose_gl
    from mmtele.simulation.mujoco_run import MujocoSimulation
    from mmtele.studies.mujoco_cases import case_figures, scenario

    choose_gl()
    sc = scenario(label)
    r = MujocoSimulation(sc, keep=True).run()
    rec = Record(r.record, r.columns)
    metrics = compute_metrics(r.record, r.columns, sc, r.counters, r.wall_s)
    return case_figures(sc, rec, metrics), rec


@pytest.mark.parametrize("label", CASES)
def test_a_mujoco_case_holds_its_grasp_and_its_estimators(label: str) -> None:
    fig, rec = _run(label)
    assert float(np.min(rec("F1_true"))) > 1.0  # the contact is never lost while held
    # the declared noise is the sensor's: the detector reads no change in the flexcomp's misfit
    assert fig["resets"]["flexible"] <= 3 and fig["resets"]["inertial"] <= 1  # no reset loop
    if "noise x4" not in label and "wrist noise" not in label:
        assert fig["mass_within_1pct_after_motion_s"] <= 5.0
        assert fig["mass_worst_error_moving_pct"] <= 1.0
    # the mass is never flagged while it is more than 1 % off, at every wrist noise (at 0.1 N
    # the motion's onsets pull it 1.75 % off: not flagged then, docs/mujoco.md)
    assert fig["mass_flagged_outside_1pct_ticks"] == 0
    if "width" in label or "held" in label:
        pass
    elif label.startswith(("soft", "heavier")):
        assert abs(fig["K_error_pct"]) < 2.0 and abs(fig["n_error_pct"]) < 2.0
        assert abs(fig["B_error_pct"]) < 10.0
        # against the best its own memory allows, within 5 s of the squeeze's start
        assert abs(fig["K_error_vs_memory_pct"]) < 2.0
        assert fig["K_within_2pct_of_memory_s"] <= 5.0
    else:  # the stiffer block: its contact's own K changes threefold while squeezed
        assert fig["contact_K_change_pct"] > 100.0
        assert abs(fig["K_error_vs_memory_pct"]) < 5.0 and abs(fig["n_error_vs_memory_pct"]) < 2.0
    if label.startswith(("soft", "stiffer")) and "width" not in label:
        # the block creeps along the pads in the held grip and K drifts 13-17 % with it (n
        # 2.5 %): not flagged identifiable (docs/mujoco.md)
        assert fig["held_identifiable"]["K"] < 0.15 and fig["held_identifiable"]["n"] < 0.2
    assert fig["held_identifiable"]["B"] <= fig["held_identifiable"]["K"]  # B = (B/K) K
    if "width" in label and fig["reference_determined"]:
        # the squeeze's own data do not pin the width to 0.2 mm: its free fit over the three
        # 4 s windows moves by more than that, and by more than three of its standard errors
        assert fig["w0_window_spread_mm"] > 0.2
        assert fig["w0_window_spread_mm"] > 3.0 * fig["w0_window_se_mm"]
        # along the width the residual barely changes while K does, and it is many times the
        # pad's noise: the model's misfit, not the noise, places the width
        assert fig["w0_profile_rms_rise_pct"] < 10.0 and fig["w0_profile_K_ratio"] > 2.0
        assert fig["residual_over_noise"] > 10.0
    if "width" in label:
        assert fig["w0_below_grip_in_contact_ticks"] == 0  # never below the grip in contact
        assert fig["predicted_zero_in_contact_ticks"] == 0  # never locked out of the contact
        assert fig["w0_flagged_uncovered_ticks"] == 0  # never a wrong width flagged
    if "held" in label:  # nothing excites the width: it stays where it started
        assert fig["w0_worst_error_after_1s_mm"] == 0.0
        assert not fig["reference_determined"]  # and no K, n, B error is claimed
