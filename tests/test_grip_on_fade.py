"""A hand closes when the force it pushed against fades: while the operator side's force is
faded, the robot side's grip closes no further than the width it held on a healthy link (less
``safety.grip_margin``), says so, and follows again once the force is back. With
``grip_on_fade: follow`` (a scripted operator) it follows the hand, and squeezes."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from mmtele.analysis.claims import conclude
from mmtele.analysis.summary import Record, compute_metrics
from mmtele.scenario import load_scenario
from mmtele.simulation import build

OUT = (5.0, 3.0)  # the robot-to-operator link is out from 5 s for 3 s


def _run(rule: str) -> tuple[Any, Record, dict[str, Any]]:
    sc = load_scenario("teleop", [
        "duration=12", "operator.motion=[]", "operator.grip=[]",
        f"channel.backward.outage={{start: {OUT[0]}, duration: {OUT[1]}}}",
        f"safety.grip_on_fade={rule}", "safety.grip_margin=0.2 mm"])
    r = build(sc).run()
    if rule == "hold":  # and what its run says
        conclude(sc, metrics := compute_metrics(r.record, r.columns, sc, r.counters))
        r.counters["metrics"] = metrics
    return sc, Record(r.record, r.columns), r.counters


@pytest.fixture(scope="module")
def runs() -> dict[str, tuple[Any, Record, dict[str, Any]]]:
    return {rule: _run(rule) for rule in ("hold", "follow")}


def test_a_faded_grip_closes_no_further_than_it_held(runs: dict[str, Any]) -> None:
    sc, c, counters = runs["hold"]
    _, f, _ = runs["follow"]
    t = c("t")
    before = (t > OUT[0] - 1.0) & (t < OUT[0])
    faded = (t > OUT[0] + 0.5) & (t < OUT[0] + OUT[1])
    healthy_w = float(np.median(c("w_grip_dev")[before]))  # what the hand commanded
    # the hand closed once its force faded (its integral had pushed against the force), in both
    # runs: the rule acts on the robot side only
    for rec in (c, f):  # by more than 4 mm (docs/security.md says so)
        assert rec("w_grip_dev")[faded].min() < healthy_w - 4e-3
    # following it, the robot squeezed; holding, it stayed within the margin (and the servo's
    # own lag) of where it was
    w_hold, w_follow = c("w_true")[faded], f("w_true")[faded]
    assert w_hold.min() >= healthy_w - sc.safety.grip_margin - 2e-4
    assert w_follow.min() < w_hold.min() - 4e-4
    assert 2.0 * c("F1_true")[faded].max() < f("F1_true")[faded].max()  # more than doubled
    held = counters["safety"]
    assert held["grip_held_ticks"] > 0 and held["grip_raised_max_mm"] > 0.5
    assert runs["follow"][2]["safety"]["grip_held_ticks"] == 0


def test_once_the_force_is_back_the_grip_follows_again(runs: dict[str, Any]) -> None:
    sc, c, _ = runs["hold"]
    t = c("t")
    late = t > OUT[0] + OUT[1] + sc.link_timeout + sc.operator_side.fade_time + 1.0
    assert np.all(c("fade_gain_render")[late] == 1.0)
    # the gripper is told the device's width as the hand held it, one forward delay (and the
    # tick the command waits to be taken) later
    lag = sc.ticks(sc.channel.forward.delay) + 1
    i = np.flatnonzero(late)
    assert np.array_equal(c("w_cmd_rx")[i], c("w_grip_dev")[i - lag])


def test_the_run_says_it_held_the_grip(runs: dict[str, Any]) -> None:
    _, _, counters = runs["hold"]
    said = [w for w in counters["metrics"]["warnings"] if w["code"] == "grip_held"]
    assert len(said) == 1 and said[0]["figure"] == counters["safety"]["grip_held_ticks"]
