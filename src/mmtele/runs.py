"""Run folders: execute a scenario into ``runs/<name>/``, or regenerate a folder's report.

This is the imperative shell around the simulation: it owns the files and the progress bar; the
blocks it drives know nothing of either. A run folder holds::

    timeseries.parquet   every column of the record, one row per tick (only the ticks that ran,
                         if the run was interrupted; metrics.json then says "incomplete")
    scenario.yaml        the resolved scenario, every default filled in
    metrics.json         every metric of DESIGN.md section 9 that applies
    *.png, report.html   the figures and the report that shows them
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

from mmtele.analysis.summary import compute_metrics
from mmtele.analysis.timeseries import (
    METRICS,
    SCENARIO,
    TIMESERIES,
    read_scenario,
    read_timeseries,
    write_metrics,
    write_scenario,
    write_timeseries,
)
from mmtele.errors import LogFileError
from mmtele.experiment import build
from mmtele.experiment.record import COLUMNS
from mmtele.scenario import Scenario

COLUMNS_T = tuple(COLUMNS)


def write_report(run_dir: Path, record: Any, columns: tuple[str, ...], sc: Scenario,
                 metrics: dict[str, Any]) -> Path:
    """Figures and ``report.html`` for a run (imports matplotlib only when called)."""
    from mmtele.analysis.report import write_figures, write_html

    figures = write_figures(run_dir, record, columns, sc)
    return write_html(run_dir, sc, metrics, figures)


def execute(
    sc: Scenario,
    out_dir: Path,
    progress: Callable[[int], None] | None = None,
    report: bool = True,
) -> tuple[dict[str, Any], Path]:
    """Run a scenario and write its folder; returns ``(metrics, run_dir)``."""
    run_dir = Path(out_dir)
    try:
        run_dir.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise LogFileError(f"cannot create run folder {str(run_dir)!r}: {exc.strerror}") from None
    write_scenario(run_dir / SCENARIO, sc)
    sim = build(sc)
    try:
        result = sim.run(progress=progress)
    except KeyboardInterrupt:
        # keep what ran: the rows so far are a readable, shorter recording
        done = sim.record[: sim.k]
        write_timeseries(run_dir / TIMESERIES, done, COLUMNS_T)
        partial = compute_metrics(done, COLUMNS_T, sc, sim.counters())
        partial["incomplete"] = {"ticks": int(sim.k), "of": sc.n_ticks}
        write_metrics(run_dir / METRICS, partial)
        raise
    write_timeseries(run_dir / TIMESERIES, result.record, result.columns)
    metrics = compute_metrics(result.record, result.columns, sc, result.counters, result.wall_s)
    write_metrics(run_dir / METRICS, metrics)
    if report:
        write_report(run_dir, result.record, result.columns, sc, metrics)
    return metrics, run_dir


def regenerate(run_dir: Path) -> tuple[dict[str, Any], Path]:
    """Recompute the metrics and redraw the figures of an existing run folder."""
    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise LogFileError(f"run folder {str(run_dir)!r} does not exist")
    sc = read_scenario(run_dir / SCENARIO)
    record, columns = read_timeseries(run_dir / TIMESERIES)
    if record.shape[0] > sc.n_ticks or record.shape[0] == 0:
        raise LogFileError(f"time series in {str(run_dir)!r} has {record.shape[0]} rows, its "
                           f"scenario {sc.n_ticks}: they do not belong together")
    old: dict[str, Any] = {}
    if (run_dir / METRICS).is_file():
        from mmtele.analysis.timeseries import read_metrics

        try:
            old = read_metrics(run_dir / METRICS)
        except LogFileError:
            old = {}
    metrics = compute_metrics(record, columns, sc, old.get("counters"), old.get("wall_s"))
    if record.shape[0] < sc.n_ticks:
        metrics["incomplete"] = {"ticks": int(record.shape[0]), "of": sc.n_ticks}
    write_metrics(run_dir / METRICS, metrics)
    path = write_report(run_dir, record, columns, sc, metrics)
    return metrics, path
