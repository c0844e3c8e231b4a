"""The live sides run the simulation's own steps: ticked in lockstep in one process, with frames
handed over directly, the robot side's record equals a simulated run's to the bit."""

from __future__ import annotations

import time

import numpy as np

from mmtele.runtime.sides import OperatorSide, RobotSide
from mmtele.scenario import load_scenario
from mmtele.simulation import build
from mmtele.simulation.record import COLUMNS

ROBOT = ("K_hat", "B_hat", "n_hat", "m_x_hat", "F1_meas", "f_wrist_z_meas", "F1_true",
         "p_ee_x_true", "w_true", "w_cmd_rx", "F1_hat", "K_std_hat")


def test_the_robot_side_live_is_the_simulated_robot_side() -> None:
    sc = load_scenario("live", ["master.operator=position", "duration=6",
                                "operator.motion=[{start: 1, duration: 4, frequency: 0.5, "
                                "amplitude: [0.05, 0.05]}]",
                                "operator.grip=[{start: 1, duration: 4, frequency: 0.25, "
                                "amplitude: 0.003}]"])
    n = sc.n_ticks
    op, robot = OperatorSide(sc, n), RobotSide(sc, n)
    for k in range(n):  # the operator's command reaches the robot side in the same tick
        now = time.perf_counter()
        robot.tick(k, now, [(now, op.tick(k, now, []))])
    assert robot._tick.entry is not None  # the fast path was taken
    sim = build(sc).run().record
    for name in ROBOT:
        i = COLUMNS.index(name)
        assert np.array_equal(robot.rec[:, i], sim[:, i], equal_nan=True), name
