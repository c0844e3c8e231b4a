"""Offline replay: any recording through the robot side's filters and estimators.

A recording's measurements (a bag's, put on the tick grid by :mod:`mmtele.bag.reader`, or a run
folder's ``*_meas`` columns) run through :func:`mmtele.robot.processing.robot_side_tick`, tick
by tick, exactly as the simulation does. The result is a record with the same columns as a
simulated run's; what a recording cannot hold (the simulator's truth, the operator side) is NaN
there. A bag recorded by this project replays to the bit (``tests/test_bag.py``).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from numba import njit
from numpy.typing import NDArray

from mmtele.backends.playback import measured_from_record
from mmtele.record import N_COLUMNS, Col
from mmtele.robot.processing import robot_side_tick
from mmtele.robot.side import RobotSide
from mmtele.simulation.recorders import record_robot_side


@njit(cache=True)
def replay_ticks(y: NDArray[np.float64], h: float, rs: RobotSide,
                 rec: NDArray[np.float64], k0: int) -> None:
    """The robot side's processing over every row of ``y`` (ticks ``k0``, ``k0 + 1``, ...),
    recorded as a run records it."""
    ro = rs.ro
    for k in range(y.shape[0]):
        robot_side_tick(k0 + k, y[k], rs.cfg, rs.gate, rs.filters, rs.est, ro)
        rec[k, Col.T] = (k0 + k) * h
        record_robot_side(rec, k, y[k], ro)


class Replayer:
    """The robot side of a scenario, fed a recording's inputs a block at a time: the same
    estimates, to the bit, as one call over the whole recording."""

    def __init__(self, sc: Any, inertial_start: int = 0) -> None:
        from mmtele.simulation.builder import build_robot_side

        self.h = sc.dt
        rs = build_robot_side(sc)
        # the inertial estimator waits for the lift-off: before it the support bears the object
        self.rs = rs._replace(cfg=rs.cfg._replace(inert_start=inertial_start))
        self.k = 0

    def feed(self, y: NDArray[np.float64], rec: NDArray[np.float64] | None = None
             ) -> NDArray[np.float64]:
        """The next rows of inputs ``y`` (n, N_SENSOR); returns their record (n, N_COLUMNS),
        written into ``rec`` if given (other columns are left as they are)."""
        if rec is None:
            rec = np.full((y.shape[0], N_COLUMNS), np.nan)
        replay_ticks(np.ascontiguousarray(y, dtype=np.float64), self.h, self.rs, rec, self.k)
        self.k += y.shape[0]
        return rec

    def counters(self) -> dict[str, Any]:
        """What the robot side's input gate refused, by channel and kind, how many samples
        each estimator used and skipped, and how often each reset on a detected change (the
        counters a simulated run carries)."""
        from mmtele.simulation.builder import estimator_counters, samples_rejected

        return {"samples_rejected": samples_rejected(self.rs.gate),
                **estimator_counters(self.rs)}


def replay(y: NDArray[np.float64], sc: Any, counters: dict[str, Any] | None = None,
           inertial_start: int = 0) -> NDArray[np.float64]:
    """Run the robot side of scenario ``sc`` over the inputs ``y``; returns the record
    ``(N, N_COLUMNS)`` (columns :data:`~mmtele.record.COLUMNS`). ``counters``, if
    given, receives what the robot side's input gate refused, by channel and kind. The inertial
    estimator folds in nothing before row ``inertial_start`` (a support phase)."""
    r = Replayer(sc, inertial_start)
    rec = r.feed(y)
    if counters is not None:
        counters.update(r.counters())
    return rec


def offline_last(sc: Any, n: int) -> NDArray[np.float64]:
    """The reference a live run on a recording (``robot.backend: playback``) is judged against:
    the last record row of this replay of the recording's first ``n`` ticks, under the same
    scenario (the registry's ``reference``)."""
    from mmtele.backends.playback import read_recording

    _, y = read_recording(Path(sc.robot.playback.file), sc.dt)
    return replay(y[:n], sc)[-1]


__all__ = ["Replayer", "measured_from_record", "offline_last", "replay", "replay_ticks"]
