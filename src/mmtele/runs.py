"""Run folders: execute a scenario into ``runs/<name>/``, or regenerate a folder's report.

This is the imperative shell around the simulation: it owns the files and the progress bar; the
blocks it drives know nothing of either. A run folder holds::

    timeseries.parquet   every column of the record, one row per tick (only the ticks that ran,
                         if the run was interrupted; metrics.json then says "incomplete")
    scenario.yaml        the resolved scenario, every default filled in
    metrics.json         every metric of docs/design.md's "Metrics" that applies
    *.png, report.html   the figures and the report that shows them
    bag/                 with ``bag=True``: the run as a ROS 2 bag (MCAP), split per half
                         second so a run cut short leaves a readable bag (mmtele.bag.writer)
"""

from __future__ import annotations

import warnings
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
from mmtele.scenario import Scenario
from mmtele.simulation import build
from mmtele.simulation.record import COLUMNS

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
    bag: bool = False,
) -> tuple[dict[str, Any], Path]:
    """Run a scenario and write its folder; returns ``(metrics, run_dir)``. With ``bag`` the run
    is also recorded, second by second as it runs, into ``run_dir/bag``."""
    run_dir = Path(out_dir)
    try:
        run_dir.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise LogFileError(f"cannot create run folder {str(run_dir)!r}: {exc.strerror}") from None
    write_scenario(run_dir / SCENARIO, sc)
    sim = build(sc)
    chunk = 5000
    if bag:
        import shutil

        from mmtele.bag.writer import BagRecorder

        shutil.rmtree(run_dir / "bag", ignore_errors=True)  # the previous run's, like its files
        recorder = BagRecorder(run_dir / "bag", sc.dt, custom_data={
            "mmtele_scenario": (run_dir / SCENARIO).read_text(encoding="utf-8")})
        chunk = recorder.split_ticks
        user_progress = progress
        written = [0]

        def progress(ran: int) -> None:  # record each second as soon as it has run
            recorder.write_rows(written[0], sim.record[written[0]:sim.k], COLUMNS_T)
            written[0] = sim.k
            if user_progress is not None:
                user_progress(ran)
    try:
        result = sim.run(chunk_ticks=chunk, progress=progress)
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


def replay_into(source: Path, out_dir: Path, scenario: str | None = None,
                overrides: list[str] | None = None, topic_map: dict[str, str] | None = None,
                finger_axis: str = "y", report: bool = True) -> tuple[dict[str, Any], Path]:
    """Replay a recording (a bag folder, a run folder, a Parquet file or a live side's journal)
    through the robot side
    and write a run folder like a simulated run's; returns ``(metrics, run_dir)``.

    The scenario (the robot side's filters and estimators, the tick) is ``scenario`` if given,
    else the one the recording carries, else ``paper``; ``overrides`` apply on top."""
    import numpy as np
    import yaml

    from mmtele.bag.messages import BagError
    from mmtele.bag.replay import measured_from_record, read_bag, replay, resample
    from mmtele.scenario import load_scenario
    from mmtele.simulation.record import COLUMNS as ALL

    source = Path(source)
    run_dir = Path(out_dir)
    embedded: str | None = None
    if (source / "metadata.yaml").is_file():
        meta = _read_bag_custom(source)
        embedded = meta.get("mmtele_scenario")
        kind = "bag"
    elif source.is_dir() and (source / TIMESERIES).is_file():
        embedded = (source / SCENARIO).read_text(encoding="utf-8") if (
            source / SCENARIO).is_file() else None
        source, kind = source / TIMESERIES, "parquet"
    elif source.suffix == ".parquet" and source.is_file():
        kind = "parquet"
    elif source.suffix == ".rows" and source.is_file():  # a live side's journal
        from mmtele.analysis.timeseries import journal_meta

        embedded = journal_meta(source).get("mmtele_scenario")
        kind = "journal"
    else:
        raise BagError(f"{str(source)!r} is neither a ROS 2 bag folder (with metadata.yaml), a "
                       "run folder, a Parquet time series nor a live side's journal (.rows)")
    try:
        run_dir.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise LogFileError(f"cannot create run folder {str(run_dir)!r}: {exc.strerror}") from None
    if scenario is not None:
        sc = load_scenario(scenario, overrides)
    elif embedded is not None:
        src = run_dir / "scenario.recorded.yaml"
        src.write_text(embedded, encoding="utf-8")
        if not isinstance(yaml.safe_load(embedded), dict):
            raise BagError(f"the scenario carried by {str(source)!r} is damaged")
        sc = load_scenario(src, overrides)
    else:
        sc = load_scenario("paper", overrides)
    if kind == "bag":
        topics, _ = read_bag(source, topic_map, finger_axis)
        y = resample(topics, sc.dt)
    else:
        from mmtele.analysis.timeseries import read_journal

        record, columns = (read_journal(source) if kind == "journal"
                           else read_timeseries(source))
        y = measured_from_record(record, columns)
    if y.shape[0] < 2:
        raise BagError(f"{str(source)!r} holds fewer than two ticks of measurements")
    sc = sc.model_copy(update={"duration": y.shape[0] * sc.dt})
    rec = replay(y, sc)
    write_scenario(run_dir / SCENARIO, sc)
    write_timeseries(run_dir / TIMESERIES, rec, tuple(ALL))
    with warnings.catch_warnings():  # a recording has no truth: those metrics are NaN
        warnings.simplefilter("ignore", RuntimeWarning)
        metrics = compute_metrics(rec, tuple(ALL), sc)
        metrics["replay"] = {"source": str(source), "kind": kind, "ticks": int(y.shape[0]),
                             "missing_samples": int(np.isnan(y).sum())}
        write_metrics(run_dir / METRICS, metrics)
        if report:
            write_report(run_dir, rec, tuple(ALL), sc, metrics)
    return metrics, run_dir


def _read_bag_custom(bag: Path) -> dict[str, Any]:
    """A bag's ``custom_data`` from its metadata.yaml (empty if it has none)."""
    import yaml

    from mmtele.bag.messages import BagError

    try:
        meta = yaml.safe_load((bag / "metadata.yaml").read_text(encoding="utf-8"))
    except (OSError, yaml.YAMLError) as exc:
        raise BagError(f"bag {str(bag)!r}: metadata.yaml is damaged: {exc}") from None
    info = meta.get("rosbag2_bagfile_information") if isinstance(meta, dict) else None
    if not isinstance(info, dict):
        raise BagError(f"bag {str(bag)!r}: metadata.yaml is not a rosbag2 metadata file")
    return dict(info.get("custom_data") or {})
