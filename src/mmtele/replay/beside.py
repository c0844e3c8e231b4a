"""Estimators beside: a second set of estimators over a run's own samples, for comparison.

The robot side's estimators see nothing but its gated, filtered sensor samples
(:func:`mmtele.robot.processing.robot_side_tick` reads only this tick's measurements), so a
second robot side fed the samples the run recorded (its ``*_meas`` columns, kept in float64)
computes, tick for tick, what a second set of estimators running beside the first would have
computed in the same run. Its parameters are recorded, never sent: the operator side renders
from the first set alone. ``paper`` runs mmtele's robust pair in front and, beside it, the
thesis's estimators (``estimation.beside``), so that one run's report sets them side by side on
the same data and reproduces the thesis's figures.

The second set runs after the first, in the same child process (:mod:`mmtele.simprocess`),
reading the run's time series back a row group at a time and writing ``beside.parquet``: the
time and what the second robot side computed, its filters' and estimators' columns. The samples
it was fed and the simulator's truth (:data:`BORROWED`) are the run's, and are read from the
run's ``timeseries.parquet`` (:class:`~mmtele.analysis.source.OverlaySource`) rather than
written twice, and so is every column the second set computed to the bit as the first did (a
filter both sets run alike, found by comparing the two files once written): ``paper``'s beside
file is 3 MB instead of 18. The operator side's columns, which this set never fed, are NaN.
Memory holds one row group of the samples and the record of one piece of it (:data:`PIECE`).
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from mmtele.record import COLUMNS
from mmtele.scenario import Scenario

BESIDE = "beside.parquet"
"""The second set's time series in a run folder (the columns of ``timeseries.parquet`` but
:data:`BORROWED`)."""
PIECE = 4096
"""Rows fed to the second robot side at a time: a row group (30 000 rows) fed whole held its
record, 30 MB in float64, and a copy of it beside the run's own memory."""
BORROWED = tuple(c for c in COLUMNS if c.endswith(("_meas", "_true")))
"""The columns the set beside shares with its run: the samples it was fed (``*_meas``) and the
simulator's truth (``*_true``)."""


def run_beside(folder: Path, sc: Scenario, timeseries: str,
               progress: Callable[[int], None] | None = None) -> dict[str, Any] | None:
    """Run the estimators beside (``sc.estimation.beside``) over the samples in
    ``folder/timeseries`` and write ``folder/beside.parquet``; returns their counters, or None
    if the scenario has none."""
    from mmtele.analysis.source import ParquetSource
    from mmtele.analysis.timeseries import TimeseriesWriter, rewrite_without, same_columns
    from mmtele.replay.replayer import Replayer, measured_from_record

    second = sc.beside()
    if second is None:
        return None
    cols = tuple(COLUMNS)
    src = ParquetSource(folder / timeseries)
    measured = tuple(c for c in cols if c.endswith("_meas"))
    own = tuple(c for c in cols if c not in BORROWED)
    mine = [cols.index(c) for c in own]
    replayer = Replayer(second)
    writer = TimeseriesWriter(folder / BESIDE, own)
    rows = np.full((PIECE, len(cols)), np.nan)  # one piece's record, reused
    try:
        for blk_meas, blk_t in zip(src.blocks(measured), src.blocks(["t"]), strict=True):
            for a in range(0, blk_meas.shape[0], PIECE):  # a row group in pieces
                n = min(PIECE, blk_meas.shape[0] - a)
                rows[:] = np.nan
                rows[:n, cols.index("t")] = blk_t[a:a + n, 0]
                replayer.feed(measured_from_record(blk_meas[a:a + n], measured), rows[:n])
                writer.append(rows[:n, mine])
            if progress is not None:
                progress(replayer.k)
        writer.close()
    except BaseException:
        writer.abort()
        raise
    # what the second set computed to the bit as the first did is read from the run's file
    shared = same_columns(folder / BESIDE, folder / timeseries,
                          [c for c in own if c != "t" and c in src.columns])
    if shared:
        rewrite_without(folder / BESIDE, shared)
    return replayer.counters()


__all__ = ["BESIDE", "BORROWED", "run_beside"]
