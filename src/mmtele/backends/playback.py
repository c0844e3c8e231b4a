"""A recorded run played back through the live robot side: ``robot.backend: playback``.

The robot side runs as it would against a robot: it takes the operator's commands over the
link, controls, filters, estimates and sends its parameters, so the operator side renders the
recorded object and the whole live chain (handshake, wire, fade, reflexes) runs on data a user
already has. The measurements are the recording's, tick by tick: the robot's state from its
``p_ee_*_meas``, ``v_ee_*_meas`` and ``w_meas`` columns and the sensor samples from every
``*_meas`` channel (:func:`measured_from_record`, which the offline replay reads them by too). The
commands the robot side writes go nowhere (the recording's robot did not obey them), so what
the robot side's controller and reflexes decide has no effect here; what it estimates is what an
offline replay of the same samples estimates, to the bit.

The recording is ``robot.playback.file``: a Parquet time series (a run folder's
``timeseries.parquet``, a live robot side's ``robot.parquet``) or a run folder holding one,
read whole when the side is built (150 s at 1 kHz: 10 MB). Its tick must be the scenario's
``dt``. Past its last row the backend raises a :class:`~mmtele.seam.BackendError` naming how
long it is; the side's journal keeps every tick up to there."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from mmtele.errors import BagError, LogFileError, ScenarioError
from mmtele.seam import (
    N_SENSOR,
    S_F1,
    S_F_WRIST,
    S_P,
    S_V,
    S_W,
    BackendError,
    RobotBackend,
    RobotMeasurement,
)

_STATE = (*(f"p_ee_{a}_meas" for a in "xyz"), *(f"v_ee_{a}_meas" for a in "xyz"), "w_meas")


class PlaybackRobot(RobotBackend):
    """The rows of a recording as a robot backend: ``state`` (n, 7): end-effector position [m],
    velocity [m/s] and the gripper's width [m]; ``y`` (n, N_SENSOR): the sensor samples in bank
    order; ``h``: the tick [s]; ``source``: where they came from (for its messages)."""

    def __init__(self, state: NDArray[np.float64], y: NDArray[np.float64], h: float,
                 source: str) -> None:
        self.state, self.y, self.h, self.source = state, y, h, source
        self.played = 0

    def read(self, k: int, meas: NDArray[np.float64]) -> None:
        if k >= self.y.shape[0]:
            raise BackendError(f"the recording {self.source} ends after {self.y.shape[0]} "
                               f"ticks ({self.y.shape[0] * self.h:g} s); run the side no "
                               "longer than that (--duration)")
        s = self.state[k]
        meas[RobotMeasurement.STAMP] = k * self.h
        meas[RobotMeasurement.P_EE:RobotMeasurement.P_EE + 3] = s[0:3]
        meas[RobotMeasurement.V_EE:RobotMeasurement.V_EE + 3] = s[3:6]
        meas[RobotMeasurement.W] = s[6]
        meas[RobotMeasurement.WDOT] = 0.0 if k == 0 else (s[6] - self.state[k - 1, 6]) / self.h
        meas[RobotMeasurement.F_GRIP] = self.y[k, S_F1]

    def write(self, k: int, cmd: NDArray[np.float64], meas: NDArray[np.float64]) -> None:
        s = int(RobotMeasurement.SENSORS)
        meas[s:s + N_SENSOR] = self.y[k]
        self.played = k + 1

    def summary(self) -> dict[str, Any]:
        return {"source": self.source, "rows": int(self.y.shape[0]), "played": self.played}


def measured_from_record(record: NDArray[np.float64], columns: Sequence[str]
                         ) -> NDArray[np.float64]:
    """The robot side's inputs from a run's time series (its ``*_meas`` columns), one row per
    tick in the sensor bank's order."""
    index = {c: i for i, c in enumerate(columns)}
    names = {S_F1: "F1_meas", S_W: "w_meas"}
    for i, ax in enumerate("xyz"):
        names[S_P + i] = f"p_ee_{ax}_meas"
        names[S_V + i] = f"v_ee_{ax}_meas"
        names[S_F_WRIST + i] = f"f_wrist_{ax}_meas"
    missing = [n for n in names.values() if n not in index]
    if missing:
        raise BagError(f"time series lacks the measured columns {', '.join(missing)}")
    y = np.empty((record.shape[0], N_SENSOR))
    for ch, name in names.items():
        y[:, ch] = record[:, index[name]]
    return y


def read_recording(path: Path, dt: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The robot's state and the sensor samples of the recording at ``path`` (a Parquet time
    series, or a run folder holding ``timeseries.parquet``), checked against the tick ``dt``."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    path = Path(path)
    if path.is_dir():
        path = path / "timeseries.parquet"
    if not path.is_file():
        raise LogFileError(f"recording {str(path)!r} does not exist")
    names = ("t", *_STATE, "F1_meas", *(f"f_wrist_{a}_meas" for a in "xyz"))
    try:
        have = pq.ParquetFile(path).schema_arrow.names
        missing = [c for c in names if c not in have]
        if missing:
            raise LogFileError(f"{str(path)!r} lacks the measured columns {', '.join(missing)}")
        table = pq.read_table(path, columns=list(names))
        rec = np.column_stack([table.column(c).to_numpy().astype(np.float64) for c in names])
    except (pa.ArrowException, OSError, ValueError) as exc:
        raise LogFileError(f"recording {str(path)!r} is damaged: {exc}") from None
    if rec.shape[0] < 2:
        raise LogFileError(f"{str(path)!r} holds fewer than two ticks")
    step = float(np.median(np.diff(rec[: min(rec.shape[0], 1000), 0])))
    if not abs(step - dt) <= 1e-3 * dt:
        raise LogFileError(f"{str(path)!r} was recorded every {step * 1e3:g} ms; the "
                           f"scenario's tick is {dt * 1e3:g} ms (dt)")
    return np.ascontiguousarray(rec[:, 1:8]), measured_from_record(rec[:, 1:], names[1:])


def live_robot(sc: Any, robot: Any) -> PlaybackRobot:
    """The registry's builder (:mod:`mmtele.backends.registry`): the scenario's recording
    (``robot.playback.file``), read now, before the side's clock starts (``robot``, the
    simulated bundle, is not used)."""
    file = sc.robot.playback.file
    if file is None:
        raise ScenarioError("robot.backend: playback needs robot.playback.file, the recording "
                            "to play (a run folder or a Parquet time series)")
    state, y = read_recording(Path(file), sc.dt)
    return PlaybackRobot(state, y, sc.dt, str(file))


__all__ = ["PlaybackRobot", "live_robot", "measured_from_record", "read_recording"]
