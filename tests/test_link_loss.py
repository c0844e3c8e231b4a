"""A 2 s outage of the robot-to-operator link: the forces fade to zero without a jump, and come
back smoothly."""

from __future__ import annotations

import numpy as np
import pytest

from mmtele.analysis.summary import Record, compute_metrics
from mmtele.scenario import load_scenario
from mmtele.simulation import build


@pytest.fixture(scope="module")
def outage():  # type: ignore[no-untyped-def]
    sc = load_scenario("paper", ["duration=40", "operator.motion=[{start: 2, duration: 36, "
                                 "frequency: 0.5, amplitude: [0.05, 0.05], phase: [0, 1.5708]}]",
                                 "analysis.inertial_windows={}", "analysis.flexible_windows={}",
                                 "channel.backward.outage={start: 20, duration: 2}"])
    r = build(sc).run()
    return sc, Record(r.record, r.columns), compute_metrics(r.record, r.columns, sc, r.counters)


def test_forces_fade_to_zero_without_a_jump(outage) -> None:  # type: ignore[no-untyped-def]
    sc, c, metrics = outage
    t = c("t")
    finger = c("F_finger_render")
    hand = np.linalg.norm(np.column_stack([c(f"f_hand_{ax}_render") for ax in "xyz"]), axis=1)
    lost_from = 20.0 + sc.channel.backward.delay  # the last packet before the outage arrives
    faded_by = 20.0 + sc.link_timeout + sc.operator_side.fade_time + 0.01
    assert finger[(t > 15) & (t < 20)].min() > 1.0  # rendering before the outage
    assert np.all(finger[(t > faded_by) & (t < 22.0)] == 0.0)
    assert np.all(hand[(t > faded_by) & (t < 22.0)] == 0.0)
    window = (t > lost_from) & (t < faded_by)
    step = np.abs(np.diff(finger))[window[1:]]
    assert step.max() < 0.05  # N per ms: a fade, not a cut (the force was ~6.6 N)
    assert metrics["rendered"]["fade_min"] == 0.0
    assert metrics["counters"]["link_backward"]["lost_to_outage"] == 200


def test_recovery_is_smooth(outage) -> None:  # type: ignore[no-untyped-def]
    sc, c, _ = outage
    t = c("t")
    finger = c("F_finger_render")
    back = (t > 22.0) & (t < 24.0)
    assert np.abs(np.diff(finger))[back[1:]].max() < 0.05
    assert finger[(t > 23.5) & (t < 25)].min() > 1.0  # rendering again


def test_robot_side_holds_during_a_command_outage() -> None:
    sc = load_scenario("paper", ["duration=30", "operator.motion=[{start: 2, duration: 26, "
                                 "frequency: 0.5, amplitude: [0.05, 0.05]}]",
                                 "analysis.inertial_windows={}", "analysis.flexible_windows={}",
                                 "channel.forward.outage={start: 21, duration: 2}"])
    r = build(sc).run()
    c = Record(r.record, r.columns)
    t = c("t")
    # after the link timeout the robot side brakes to a stop (within 0.1 s from this speed) and
    # holds there: no jump, no drift
    held = (t > 21.0 + sc.channel.forward.delay + sc.link_timeout + 0.1) & (t < 23.0)
    p_rx = np.column_stack([c(f"p_cmd_{ax}_rx") for ax in "xyz"])[held]
    assert np.ptp(p_rx, axis=0).max() == 0.0
    v = np.column_stack([c(f"v_ee_{ax}_true") for ax in "xyz"])[held]
    assert np.abs(v[-200:]).max() < 1e-3
