"""The general path (both sides against backends that are Python objects) computes the fused
loop's record to the bit with the simulated backends, and runs any object that speaks the seam."""

from __future__ import annotations

import numpy as np
import pytest

from mmtele.backends.sim_robot import SimRobotBackend
from mmtele.record import COLUMNS
from mmtele.scenario import load_scenario
from mmtele.seam import DeviceBackend, DeviceState
from mmtele.simulation import build
from mmtele.simulation.general import GeneralRun

SHORT = ["duration=8", "analysis.inertial_windows={}", "analysis.flexible_windows={}",
         "operator.motion=[{start: 1, duration: 6, frequency: 0.5, amplitude: [0.05, 0.05]}]",
         "operator.grip=[{start: 1, duration: 6, frequency: 0.25, amplitude: 0.003}]"]
CASES = {
    "paper, lossy jittered channel": ("paper-squeeze", [
        "channel.forward.delay=20 ms", "channel.forward.jitter=5 ms",
        "channel.backward.delay=30 ms", "channel.backward.loss=0.2"]),
    "hand, Kelvin-Voigt, deadband": ("paper-squeeze", [
        "operator_side.operator=hand", "estimation.flexible.method=kelvin_voigt",
        "channel.deadband=0.02"]),
    "wave variables": ("paper-squeeze", ["operator_side.operator=hand",
                                         "operator_side.architecture=wave",
                                         "channel.backward.delay=10 ms"]),
}


@pytest.mark.parametrize("case", list(CASES))
def test_the_general_path_is_the_fused_loop(case: str) -> None:
    name, sets = CASES[case]
    sc = load_scenario(name, [*SHORT, *sets])
    fused = build(sc).run().record
    general = GeneralRun(build(sc)).run()
    for i, c in enumerate(COLUMNS):
        assert np.array_equal(general[:, i], fused[:, i], equal_nan=True), c


class LoggingRobot(SimRobotBackend):
    """Another robot backend: the simulated one, seen only through the seam, counting calls."""

    reads = writes = 0

    def read(self, k: int, meas: np.ndarray) -> None:
        self.reads += 1
        super().read(k, meas)

    def write(self, k: int, cmd: np.ndarray, meas: np.ndarray) -> None:
        self.writes += 1
        super().write(k, cmd, meas)


class StillDevice(DeviceBackend):
    """A device backend that is a plain object: a handle held still, gripper at 54 mm."""

    def __init__(self) -> None:
        self.forces: list[np.ndarray] = []

    def read(self, k: int, state: np.ndarray) -> None:
        state[:] = 0.0
        state[DeviceState.STAMP] = k * 1e-3
        state[DeviceState.P:DeviceState.P + 3] = (0.45, 0.0, 0.35)
        state[DeviceState.W] = 0.054

    def write(self, k: int, force: np.ndarray) -> None:
        self.forces.append(force.copy())


def test_any_backend_that_speaks_the_seam_runs() -> None:
    sc = load_scenario("paper-squeeze", [*SHORT, "duration=2", "operator.motion=[]",
                                         "operator.grip=[]"])
    sim = build(sc)
    robot, device = LoggingRobot(sim.robot), StillDevice()
    rec = GeneralRun(sim, robot, device).run()
    assert robot.reads == robot.writes == sc.n_ticks
    assert len(device.forces) == sc.n_ticks
    c = {n: rec[:, COLUMNS.index(n)] for n in ("p_hand_x_dev", "w_grip_dev",
                                               "F_finger_render", "p_cmd_x_rx")}
    assert (c["p_hand_x_dev"] == 0.45).all() and (c["w_grip_dev"] == 0.054).all()
    assert (c["p_cmd_x_rx"][1:] == 0.45).all()  # the robot follows the still handle
    # the finger force felt on the device: the held grip, about 13 N per finger, scaled by 2
    assert np.array([f[3] for f in device.forces])[-1] == pytest.approx(
        c["F_finger_render"][-1]) and 4.0 < c["F_finger_render"][-1] < 8.0
