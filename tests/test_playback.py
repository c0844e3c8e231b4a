"""The shipped recorded-data robot backend (``robot.backend: playback``): a run's measurements
played back through the live robot side give the estimates an offline replay of the same
samples gives, to the bit; a recording too short, of another tick, or not named is refused in
one line."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

from mmtele.errors import LogFileError, ScenarioError
from mmtele.record import COLUMNS
from mmtele.scenario import load_scenario
from mmtele.seam import BackendError

pytestmark = pytest.mark.filterwarnings("ignore:duration 2 s is shorter")


@pytest.fixture(scope="module")
def recording(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, np.ndarray]:
    from mmtele.analysis.timeseries import TimeseriesWriter
    from mmtele.simulation import build

    rec = build(load_scenario("paper-squeeze", ["duration=2"])).run().record
    path = tmp_path_factory.mktemp("rec") / "timeseries.parquet"
    w = TimeseriesWriter(path, tuple(COLUMNS))
    w.append(rec)
    w.close()
    return path, rec


def _side(path: Path, extra: list[str] | None = None) -> tuple[Any, Any]:
    from mmtele.runtime.sides import LiveRobotSide, warm_up

    sc = load_scenario("paper-squeeze", ["duration=2", "robot.backend=playback",
                                         f"robot.playback.file={path.parent}", *(extra or [])])
    warm_up(sc)
    return sc, LiveRobotSide(sc, sc.n_ticks)


def test_a_recording_through_the_live_robot_side_estimates_as_a_replay_does(
        recording: tuple[Path, np.ndarray]) -> None:
    from mmtele.backends.playback import PlaybackRobot
    from mmtele.replay.replayer import measured_from_record, replay
    from mmtele.runtime.sides import record_rows, run_side

    path, rec = recording
    sc, side = _side(path)
    run_side(side, None, sc.n_ticks)
    assert isinstance(side.backend, PlaybackRobot)
    assert side.summary()["backend"] == {"source": str(path.parent), "rows": sc.n_ticks,
                                         "played": sc.n_ticks}
    live = record_rows(side, sc.n_ticks)
    off = replay(measured_from_record(rec, COLUMNS), sc)
    for name in ("K_hat", "n_hat", "B_hat", "m_x_hat", "F1_filt", "w0_hat", "K_std_hat"):
        i = COLUMNS.index(name)
        assert np.array_equal(live[:, i], off[:, i], equal_nan=True), name
    assert np.isfinite(live[-1, COLUMNS.index("K_hat")])


def test_past_its_end_the_recording_stops_the_side_with_its_length(
        recording: tuple[Path, np.ndarray]) -> None:
    from mmtele.runtime.sides import run_side

    path, _ = recording
    sc, side = _side(path)
    with pytest.raises(BackendError, match=r"ends after 2000 ticks \(2 s\)"):
        run_side(side, None, sc.n_ticks + 10)


def test_a_recording_not_named_or_of_another_tick_is_refused(
        recording: tuple[Path, np.ndarray], tmp_path: Path) -> None:
    from mmtele.runtime.sides import LiveRobotSide

    sc = load_scenario("paper-squeeze", ["duration=2", "robot.backend=playback"])
    with pytest.raises(ScenarioError, match="needs robot.playback.file"):
        LiveRobotSide(sc, sc.n_ticks)
    from mmtele.analysis.timeseries import TimeseriesWriter

    _, rec = recording
    slow = rec.copy()
    slow[:, COLUMNS.index("t")] *= 2.0  # every 2 ms
    w = TimeseriesWriter(tmp_path / "timeseries.parquet", tuple(COLUMNS))
    w.append(slow)
    w.close()
    with pytest.raises(LogFileError, match="recorded every 2 ms; the scenario's tick is 1 ms"):
        _side(tmp_path / "timeseries.parquet")
    with pytest.raises(LogFileError, match="does not exist"):
        _side(tmp_path / "none" / "x")


def test_the_reports_run_line_names_what_stood_in_the_robots_place() -> None:
    from mmtele.analysis.report import _run_line
    from mmtele.scenario import load_scenario

    played = load_scenario("live", ["robot.backend=playback",
                                    "robot.playback.file=runs/<mine>"])
    line = _run_line(played, {}, "5 x real time")
    assert "robot backend playback playing back runs/&lt;mine&gt;;" in line
    assert "robot backend" not in _run_line(load_scenario("live"), {}, "5 x real time")
