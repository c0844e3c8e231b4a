"""The backend registry is the one place a backend's name means something: its names are the
scenario schema's, nothing else in the package compares a backend's name, and a new backend
needs only its own module and its row (here a recorded-data robot backend, defined in this file
and registered for the test like the shipped ``playback`` one, plays a run's measurements back
through the live robot side, which estimates from them what an offline replay of the same
samples does)."""

from __future__ import annotations

import re
import typing
from pathlib import Path

import numpy as np
import pytest

from mmtele.backends import registry
from mmtele.backends.registry import DEVICES, ROBOTS, RobotKind, robot_kind
from mmtele.record import COLUMNS
from mmtele.scenario import DeviceConfig, RobotConfig, load_scenario
from mmtele.seam import N_SENSOR, RobotBackend, RobotMeasurement

SRC = Path(__file__).resolve().parents[1] / "src" / "mmtele"


def _literal(model: type, field: str) -> set[str]:
    return set(typing.get_args(model.model_fields[field].annotation))


def test_the_registry_names_are_the_schemas() -> None:
    assert set(ROBOTS) == _literal(RobotConfig, "backend")
    assert set(DEVICES) == _literal(DeviceConfig, "backend")
    for kind in ROBOTS.values():
        assert kind.compiled == (kind.live is None)  # a Python backend says how it is built
    assert [k.name for k in ROBOTS.values() if k.compiled] == [registry.SIMULATED_ROBOT]


def test_nothing_else_compares_a_backends_name() -> None:
    names = "|".join(sorted({*ROBOTS, *DEVICES}))
    attribute = re.compile(r"\.backend\s*(==|!=|in\s|not\s+in\s)")  # sc.robot.backend == ...
    literal = re.compile(rf"""(==|!=)\s*["']({names})["']|["']({names})["']\s*(==|!=)""")
    found = []
    for path in SRC.rglob("*.py"):
        if path.relative_to(SRC).as_posix() in ("backends/registry.py", "scenario/schema.py"):
            continue
        for i, line in enumerate(path.read_text().splitlines(), start=1):
            if attribute.search(line) or ("backend" in line and literal.search(line)):
                found.append(f"{path.relative_to(SRC)}:{i}: {line.strip()}")
    assert found == []


class Playback(RobotBackend):
    """A recorded run's measurements, tick by tick: the robot's state and its sensor samples
    from the record's ``*_meas`` columns."""

    def __init__(self, record: np.ndarray) -> None:
        col = {c: i for i, c in enumerate(COLUMNS)}
        self.state = np.stack([record[:, col[f"p_ee_{a}_meas"]] for a in "xyz"]
                              + [record[:, col[f"v_ee_{a}_meas"]] for a in "xyz"]
                              + [record[:, col["w_meas"]]], axis=1)
        from mmtele.replay.replayer import measured_from_record

        self.y = measured_from_record(record, COLUMNS)
        self.started = self.stopped = 0

    def start(self) -> None:
        self.started += 1

    def read(self, k: int, meas: np.ndarray) -> None:
        meas[RobotMeasurement.STAMP] = k * 1e-3
        meas[RobotMeasurement.P_EE:RobotMeasurement.P_EE + 3] = self.state[k, :3]
        meas[RobotMeasurement.V_EE:RobotMeasurement.V_EE + 3] = self.state[k, 3:6]
        meas[RobotMeasurement.W] = self.state[k, 6]

    def write(self, k: int, cmd: np.ndarray, meas: np.ndarray) -> None:
        s = int(RobotMeasurement.SENSORS)
        meas[s:s + N_SENSOR] = self.y[k]

    def stop(self) -> None:
        self.stopped += 1

    def summary(self) -> dict[str, int]:
        return {"rows": int(self.y.shape[0])}


RECORDED: dict[str, np.ndarray] = {}


def playback_robot(sc: object, robot: object) -> Playback:
    return Playback(RECORDED["run"])


@pytest.mark.filterwarnings("ignore:duration 2 s is shorter")
def test_a_new_backend_takes_its_module_and_its_row(monkeypatch: pytest.MonkeyPatch) -> None:
    from mmtele.replay.replayer import replay
    from mmtele.runtime.sides import LiveRobotSide, record_rows, run_side, warm_up
    from mmtele.simulation import build

    sc = load_scenario("paper-squeeze", ["duration=2"])
    RECORDED["run"] = build(sc).run().record
    monkeypatch.setitem(ROBOTS, "recorded", RobotKind(
        "recorded", "a recorded run's measurements", live=f"{__name__}:playback_robot",
        simulated=False))
    # the schema's third file is not edited here: the scenario is copied past its validation
    live = sc.model_copy(update={"robot": sc.robot.model_copy(update={"backend": "recorded"})})
    assert robot_kind(live).name == "recorded"
    warm_up(live)
    side = LiveRobotSide(live, sc.n_ticks)
    run_side(side, None, sc.n_ticks)
    be = side.backend
    assert isinstance(be, Playback) and (be.started, be.stopped) == (1, 1)
    assert side.summary()["backend"] == {"rows": sc.n_ticks}
    rec = record_rows(side, sc.n_ticks)
    off = replay(be.y, sc)
    for name in ("K_hat", "n_hat", "B_hat", "m_x_hat", "F1_filt"):
        i = COLUMNS.index(name)
        assert np.array_equal(rec[:, i], off[:, i], equal_nan=True), name
