"""The robot side's tick: bad samples are held over and counted, never fed to the filters."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mmtele.robot.processing import N_OUT, N_SENSOR, RobotOut, robot_side_tick
from mmtele.scenario import scenario_from_dict
from mmtele.simulation import build

GOOD = np.array([13.0, 0.054, 0.45, 0.0, 0.35, 0.0, 0.0, 0.0, 0.0, 0.0, 2.99])


def _robot_side():  # type: ignore[no-untyped-def]
    sim = build(scenario_from_dict({"name": "t", "duration": 1.0}))
    rs = sim.robot_side
    return rs.cfg, rs.gate, rs.filters, rs.est


def test_nan_inf_and_out_of_range_samples_are_held_and_counted() -> None:
    rcfg, gate, filters, est = _robot_side()
    out = np.zeros(N_OUT)
    for k in range(200):
        robot_side_tick(k, GOOD, rcfg, gate, filters, est, out)
    reference = out.copy()
    bad = GOOD.copy()
    bad[0] = math.nan  # finger force
    bad[1] = math.inf  # width
    bad[8] = 1e6  # wrist force far outside the sensor's range
    robot_side_tick(200, bad, rcfg, gate, filters, est, out)
    assert np.all(np.isfinite(out[: RobotOut.STD_K]))  # the thesis methods report no std
    # counted by kind: NaN, infinite, out of range
    assert gate.rejected[0, 0] == 1 and gate.rejected[1, 1] == 1 and gate.rejected[8, 2] == 1
    assert gate.rejected.sum() == 3
    # the held values are the last good ones, so the outputs carry on as if the sample repeated
    np.testing.assert_allclose(out[RobotOut.F1_FILT], reference[RobotOut.F1_FILT], rtol=1e-9)
    np.testing.assert_allclose(out[RobotOut.W_FILT], reference[RobotOut.W_FILT], rtol=1e-12)


def test_nothing_runs_until_every_channel_has_a_good_sample() -> None:
    rcfg, gate, filters, est = _robot_side()
    out = np.zeros(N_OUT)
    theta = est.flex_theta.copy()
    first = GOOD.copy()
    first[3] = math.nan
    robot_side_tick(0, first, rcfg, gate, filters, est, out)
    assert np.all(np.isnan(out)) and gate.started[0] == 0
    np.testing.assert_array_equal(est.flex_theta, theta)
    robot_side_tick(1, GOOD, rcfg, gate, filters, est, out)
    assert gate.started[0] == 1 and np.all(np.isfinite(out[: RobotOut.STD_K]))
    # the filters start at rest on the first good set
    assert out[RobotOut.F1_FILT] == pytest.approx(GOOD[0], rel=1e-12)
    assert out.shape == (N_OUT,) and GOOD.shape == (N_SENSOR,)


def test_a_tick_that_spans_several_robot_cycles_gives_rates_per_robot_time() -> None:
    # a live side slower than its robot takes the newest state and skips the cycles between:
    # a constant acceleration, sampled every one or two cycles (a quarter of them two), is
    # read as that acceleration, where the rates per tick read it 1.25 times too fast
    from mmtele.robot.processing import note_span

    a, h = 0.2, 1e-3
    rng = np.random.default_rng(0)
    spans = np.where(rng.random(3000) < 0.25, 2, 1)
    spans[:200] = 1  # the filters settle on regular ticks first
    got = {}
    for name, stamp in (("per robot time", True), ("per tick", False)):
        rcfg, gate, filters, est = _robot_side()
        out = np.zeros(N_OUT)
        cycle = 0
        acc = []
        for k, s in enumerate(spans):
            cycle += int(s)
            y = GOOD.copy()
            y[5] = a * cycle * h  # the end effector's x velocity [m/s]
            note_span(filters.span, cycle * h if stamp else k * h, h)
            robot_side_tick(k, y, rcfg, gate, filters, est, out)
            acc.append(out[RobotOut.A_FILT])
        got[name] = float(np.mean(acc[1000:]))
    assert got["per robot time"] == pytest.approx(a, rel=0.01), got
    assert got["per tick"] == pytest.approx(a * np.mean(spans[1000:]), rel=0.01), got


def test_regular_ticks_leave_the_rates_as_they_were() -> None:
    # every tick one cycle: the span never enters the arithmetic (the simulation's figures
    # stay the same to the bit)
    from mmtele.robot.processing import SPAN_SEEN, note_span

    outs = []
    for noted in (True, False):
        rcfg, gate, filters, est = _robot_side()
        out = np.zeros(N_OUT)
        for k in range(300):
            y = GOOD.copy()
            y[5] = 0.1 * math.sin(0.01 * k)
            if noted:
                note_span(filters.span, k * 1e-3, 1e-3)
            robot_side_tick(k, y, rcfg, gate, filters, est, out)
        assert filters.span[SPAN_SEEN] == 0.0
        outs.append(out.copy())
    np.testing.assert_array_equal(outs[0], outs[1])
