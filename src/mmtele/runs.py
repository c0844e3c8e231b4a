"""Run folders: execute a scenario into ``runs/<name>/``, or regenerate a folder's report.

This is the imperative shell around the simulation: it owns the files and the progress bar; the
blocks it drives know nothing of either. A run folder holds::

    manifest.json        whose folder this is: the files, their sizes, complete or incomplete
                         (mmtele.runfolder), written first and last
    timeseries.parquet   every column of the record, one row per tick, streamed to disk a row
                         group at a time as the run goes (only the ticks that ran, if the run was
                         interrupted; metrics.json then says "incomplete")
    scenario.yaml        the resolved scenario, every default filled in
    metrics.json         every metric of docs/design.md's "Metrics" that applies
    *.png, report.html   the figures and the report that shows them
    bag/                 with ``bag=True``: the run as a ROS 2 bag (MCAP), split per second so a
                         run cut short leaves a readable bag (mmtele.bag.writer)

Memory holds a piece of the run (4096 ticks) and one row group, whatever the run's length: the
analysis reads the Parquet file back a window or a block at a time (mmtele.analysis.source).
``record`` chooses what stays: ``full`` (everything), ``summary`` (the metrics and the report;
the time series is deleted once analysed) or ``none`` (the metrics alone).
"""

from __future__ import annotations

import errno
import os
import shutil
import sys
import warnings
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from mmtele.backends.registry import ROBOTS, robot_kind
from mmtele.errors import LogFileError, MmteleError, RunFolderError
from mmtele.extras import require_backend
from mmtele.record import COLUMNS
from mmtele.runfolder import RunFolder, claim
from mmtele.scenario import Scenario

# what a run folder holds (mmtele.analysis.timeseries writes them; named here so the command
# line's process imports neither pyarrow nor numba while a child process simulates)
TIMESERIES = "timeseries.parquet"
SCENARIO = "scenario.yaml"
METRICS = "metrics.json"

BESIDE = "beside.parquet"  # mmtele.replay.beside
BESIDE_FIGURE = "beside.png"
FRAMES = "mujoco_frames.png"  # mmtele.backends.mujoco_frames.FRAMES, the MuJoCo run's stills
COLUMNS_T = tuple(COLUMNS)
RECORD_CHOICES = ("full", "summary", "none")
FIGURES = ("inertial_force_x.png", "inertial_force_y.png", "inertial_force_z.png",
           "flexible_force.png", "parameters.png", "spectra.png", "rendered.png", "report.html")

PARQUET_BYTES_PER_TICK = 160
"""What the time series takes on disk per tick, with a margin (measured 142 bytes, 8.5 MB per
simulated minute at 1 kHz, for the paper scenario)."""
BAG_BYTES_PER_TICK = 450
"""And the bag (measured 60 MB for the 150 s paper run, 400 bytes a tick)."""


def disk_needed(sc: Scenario, bag: bool) -> int:
    """Bytes a run of ``sc`` writes at most (its time series, which ``summary`` and ``none``
    also write before they delete it, and the bag)."""
    series = 2 if sc.estimation.beside is not None else 1  # and the estimators beside
    return sc.n_ticks * (series * PARQUET_BYTES_PER_TICK + (BAG_BYTES_PER_TICK if bag else 0)) \
        + 5_000_000


def check_recordable(sc: Scenario, bag: bool) -> None:
    """Refuse, before it starts, a run longer than one time series holds within the memory
    bound, saying what disk it would need."""
    from mmtele.analysis.timeseries import MAX_RECORD_TICKS

    if sc.n_ticks > MAX_RECORD_TICKS:
        raise RunFolderError(
            f"a {sc.duration:g} s run records {sc.n_ticks} ticks; one run records at most "
            f"{MAX_RECORD_TICKS} ticks ({MAX_RECORD_TICKS * sc.dt:g} s here), past which its "
            f"memory would grow with it. It would need about {disk_needed(sc, bag) / 1e9:.1f} GB "
            f"of disk; run it as runs of at most {MAX_RECORD_TICKS * sc.dt:g} s")


def check_disk(folder: Path, sc: Scenario, bag: bool) -> None:
    """Refuse a run the disk under ``folder`` cannot hold, before it starts."""
    need = disk_needed(sc, bag)
    probe = folder
    while not probe.exists():
        probe = probe.parent
    free = shutil.disk_usage(probe).free
    if need > free:
        raise RunFolderError(f"a {sc.duration:g} s run needs about {need / 1e9:.2f} GB of disk "
                             f"under {str(folder)!r}, which has {free / 1e9:.2f} GB free")


def _disk_error(exc: BaseException, run_dir: Path) -> MmteleError:
    """An OSError while writing the run, as one line (a full disk named as such)."""
    code = getattr(exc, "errno", None)
    if code in (errno.ENOSPC, errno.EFBIG, errno.EDQUOT):
        return LogFileError(f"the disk under {str(run_dir)!r} is full (or a file-size limit "
                            "was reached); the run folder is marked incomplete")
    if isinstance(exc, MmteleError):
        return exc
    return LogFileError(f"cannot write the run folder {str(run_dir)!r}: {exc}")


def write_report(run_dir: Path, record: Any, columns: tuple[str, ...] | None, sc: Scenario,
                 metrics: dict[str, Any], beside: Any = None) -> Path:
    """Figures and ``report.html`` for a run (imports matplotlib only when called); ``beside``:
    the estimators beside's record source, if the run has one."""
    from mmtele.analysis.report import write_figures, write_html

    figures = write_figures(run_dir, record, columns, sc, beside, metrics.get("truth_final"))
    return write_html(run_dir, sc, metrics, figures)


def beside_metrics(sc: Scenario, run_dir: Path, n_rows: int,
                   counters: dict[str, Any] | None,
                   excitation: dict[str, float] | None = None
                   ) -> tuple[dict[str, Any] | None, Any]:
    """The metrics of the estimators beside (:mod:`mmtele.replay.beside`) and their record
    source; ``(None, None)`` if the run has none, or a record cut short (an interrupted run)."""
    from mmtele.analysis.source import OverlaySource, ParquetSource
    from mmtele.analysis.summary import compute_metrics
    from mmtele.replay.beside import BORROWED

    second = sc.beside()
    path = run_dir / BESIDE
    if second is None or not path.is_file():
        return None, None
    own = ParquetSource(path)
    if own.n_rows != n_rows:
        return None, None
    run = ParquetSource(run_dir / TIMESERIES)
    # the samples and truth, and what the second set computed as the first did (left out)
    src = OverlaySource(own, run, (*BORROWED, *(c for c in run.columns
                                                if c not in own.columns and c not in BORROWED)))
    m = compute_metrics(src, None, second, None, excitation=excitation)
    out = {k: m[k] for k in ("estimators", "has_truth", "truth_final", "headline", "inertial",
                             "flexible", "validation")}
    if counters:
        out["counters"] = counters
    return out, src


def check_viewable(sc: Scenario) -> None:
    """Raise :class:`MmteleError` before anything runs if ``--view`` cannot open MuJoCo's
    viewer: the scenario's robot is not MuJoCo's, or there is no display."""
    if not robot_kind(sc).stills:
        can = ", ".join(k.name for k in ROBOTS.values() if k.stills)
        raise MmteleError(f"--view shows a robot on an engine that draws it ({can}); scenario "
                          f"{sc.name} runs robot.backend: {sc.robot.backend} (add --set "
                          "robot.backend=mujoco)")
    if not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        raise MmteleError("--view needs a display (neither DISPLAY nor WAYLAND_DISPLAY is "
                          "set); without one the report's stills show the robot")


def execute(
    sc: Scenario,
    out_dir: Path,
    progress: Callable[[int], None] | None = None,
    report: bool = True,
    bag: bool = False,
    record: str = "full",
    force: bool = False,
    view: bool = False,
    in_process: bool = False,
) -> tuple[dict[str, Any], Path]:
    """Run a scenario and write its folder; returns ``(metrics, run_dir)``. With ``bag`` the run
    is also recorded, second by second as it runs, into ``run_dir/bag``; with ``view`` (the
    MuJoCo backend) it is shown in MuJoCo's interactive viewer as it runs. ``out_dir`` must be
    new, empty, or a previous run's folder with ``force`` (:func:`mmtele.runfolder.claim`).
    With ``in_process`` the simulation runs in this process instead of a child (a sweep's
    worker: its compiled code already loaded; the record streams to disk all the same)."""
    from mmtele.analysis.limits import check_analysable

    if record not in RECORD_CHOICES:
        raise ValueError(f"record must be one of {RECORD_CHOICES}")
    check_analysable(sc)
    check_recordable(sc, bag)
    require_backend(sc)
    if view:
        check_viewable(sc)
    run_dir = Path(out_dir)
    check_disk(run_dir, sc, bag)
    folder = claim(run_dir, "run", sc.name, sc.seed, force, free=("bag",) if bag else ())
    folder.add(SCENARIO, TIMESERIES, METRICS, *((BESIDE,) if sc.estimation.beside else ()))
    if bag:
        folder.add("bag/")
    folder.write()
    with _incomplete_on_failure(folder, run_dir):
        return _execute(sc, run_dir, folder, progress, report, bag, record, view, in_process)


@contextmanager
def _incomplete_on_failure(folder: RunFolder, run_dir: Path) -> Iterator[None]:
    """A failure inside marks the folder incomplete; an OSError becomes one line (a full disk
    named as such)."""
    try:
        yield
    except KeyboardInterrupt:
        _finish_quietly(folder, "incomplete")
        raise
    except (OSError, MmteleError) as exc:
        _finish_quietly(folder, "incomplete")
        raise _disk_error(exc, run_dir) from None


def _finish_quietly(folder: RunFolder, status: str) -> None:
    try:
        folder.finish(status)
    except OSError:
        pass  # a full disk: the manifest of the start still says "incomplete"


def _execute(sc: Scenario, run_dir: Path, folder: RunFolder,
             progress: Callable[[int], None] | None, report: bool, bag: bool,
             record: str, view: bool = False,
             in_process: bool = False) -> tuple[dict[str, Any], Path]:
    from mmtele.analysis.timeseries import write_scenario
    from mmtele.simprocess import Interrupted, simulate, simulate_here

    write_scenario(run_dir / SCENARIO, sc)
    try:
        kind, a, b = (simulate_here(run_dir, bag) if in_process
                      else simulate(run_dir, bag, progress, view))
    except Interrupted as stop:
        if stop.last is not None and stop.last[0] == "interrupted":
            _, counters, ticks = stop.last
            _analyse(sc, run_dir, counters, None, report=False, incomplete=ticks)
        raise KeyboardInterrupt from None
    if kind == "error":
        if b:
            raise OSError(errno.ENOSPC, a)
        raise LogFileError(a)
    metrics = _analyse(sc, run_dir, a, b, report=report and record != "none", folder=folder)
    if record != "full":
        (run_dir / TIMESERIES).unlink()
        (run_dir / BESIDE).unlink(missing_ok=True)
    folder.finish("complete", record=record)
    return metrics, run_dir


def _analyse(sc: Scenario, run_dir: Path, counters: dict[str, Any], wall_s: float | None,
             report: bool, folder: RunFolder | None = None,
             incomplete: int | None = None) -> dict[str, Any]:
    """The metrics (and with ``report`` the figures) of the time series the child wrote."""
    from mmtele.analysis.claims import conclude
    from mmtele.analysis.source import ParquetSource
    from mmtele.analysis.summary import compute_metrics
    from mmtele.analysis.timeseries import write_metrics

    src = ParquetSource(run_dir / TIMESERIES)
    if src.n_rows < 2:
        raise LogFileError(f"the run in {str(run_dir)!r} recorded fewer than two ticks")
    counters = dict(counters)
    second, bsrc = beside_metrics(sc, run_dir, src.n_rows, counters.pop("beside", None))
    metrics = compute_metrics(src, None, sc, counters, wall_s)
    if second is not None:
        metrics["beside"] = second
    if incomplete is not None:
        metrics["incomplete"] = {"ticks": int(incomplete), "of": sc.n_ticks}
    conclude(sc, metrics)
    write_metrics(run_dir / METRICS, metrics)
    if report:
        if folder is not None:
            folder.add(*FIGURES, *((BESIDE_FIGURE,) if bsrc is not None else ()),
                       *((FRAMES,) if (run_dir / FRAMES).is_file() else ()))
            folder.write()
        write_report(run_dir, src, None, sc, metrics, bsrc)
    return metrics


def regenerate(run_dir: Path) -> tuple[dict[str, Any], Path]:
    """Recompute the metrics and redraw the figures of an existing run folder."""
    from mmtele.analysis.claims import conclude
    from mmtele.analysis.source import ParquetSource
    from mmtele.analysis.summary import compute_metrics
    from mmtele.analysis.timeseries import read_metrics, read_scenario, write_metrics

    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise LogFileError(f"run folder {str(run_dir)!r} does not exist")
    sc = read_scenario(run_dir / SCENARIO)
    src = ParquetSource(run_dir / TIMESERIES)
    if src.n_rows > sc.n_ticks or src.n_rows == 0:
        raise LogFileError(f"time series in {str(run_dir)!r} has {src.n_rows} rows, its "
                           f"scenario {sc.n_ticks}: they do not belong together")
    old: dict[str, Any] = {}
    if (run_dir / METRICS).is_file():
        try:
            old = read_metrics(run_dir / METRICS)
        except LogFileError:
            old = {}
    excitation = (old.get("replay") or {}).get("excitation")
    metrics = compute_metrics(src, None, sc, old.get("counters"), old.get("wall_s"),
                              excitation=excitation)
    second, bsrc = beside_metrics(sc, run_dir, src.n_rows,
                                  (old.get("beside") or {}).get("counters"), excitation)
    if second is not None:
        metrics["beside"] = second
    for key in ("replay", "live"):  # what the run knew besides its record
        if key in old:
            metrics[key] = old[key]
    from mmtele.runfolder import status

    if src.n_rows < sc.n_ticks or status(run_dir) == "incomplete":
        metrics["incomplete"] = {"ticks": int(src.n_rows), "of": sc.n_ticks,
                                 "manifest": status(run_dir)}
    conclude(sc, metrics)
    write_metrics(run_dir / METRICS, metrics)
    path = write_report(run_dir, src, None, sc, metrics, bsrc)
    return metrics, path


def _embedded_scenario(text: Any, source: Path, overrides: list[str] | None) -> Scenario:
    """The scenario a recording carries, validated before anything is written."""
    from mmtele.bag.messages import BagError
    from mmtele.errors import ScenarioError
    from mmtele.scenario import parse_yaml, scenario_from_dict, set_override

    what = f"the scenario carried by {str(source)!r}"
    if not isinstance(text, str):
        raise BagError(f"{what} is not text")
    try:
        data = parse_yaml(text, what)
    except ScenarioError as exc:
        raise BagError(str(exc)) from None
    if not isinstance(data, dict):
        raise BagError(f"{what} is damaged: not a mapping of keys")
    for assignment in overrides or []:
        data = set_override(data, assignment)
    return scenario_from_dict(data, source=what)


GENERIC_NAMES = frozenset({"bag", "timeseries", "robot", "operator", "beside"})
"""Names a run folder gives its own recordings: a replay of one is named after its run too."""


def default_replay_folder(source: Path) -> Path:
    """Where ``mmtele replay SOURCE`` writes without ``--out``: ``runs/replay-<name>``, where a
    run's own bag or time series (``X/bag``, ``X/timeseries.parquet``) is named after its run,
    ``X-bag``, so that replays of two runs' bags do not meet in one folder."""
    p = Path(source).resolve()
    stem = p.name.removesuffix(".parquet").removesuffix(".rows")
    name = f"{p.parent.name}-{stem}" if stem in GENERIC_NAMES and p.parent.name else stem
    return Path("runs") / f"replay-{name}"


def _recording(source: Path) -> tuple[Path, str, Any]:
    """What ``source`` is: ``(the file to read, its kind, the scenario it carries or None)``,
    the kind one of ``bag``, ``parquet`` or ``journal``; a one-line :class:`BagError` for
    anything else."""
    from mmtele.analysis.source import JournalSource
    from mmtele.bag.messages import BagError

    if (source / "metadata.yaml").is_file():
        return source, "bag", _read_bag_custom(source).get("mmtele_scenario")
    if source.is_dir() and (source / TIMESERIES).is_file():
        embedded = None
        if (source / SCENARIO).is_file():
            try:
                embedded = (source / SCENARIO).read_text(encoding="utf-8")
            except (OSError, UnicodeDecodeError) as exc:
                raise LogFileError(f"scenario {str(source / SCENARIO)!r} is damaged: "
                                   f"{exc}") from None
        return source / TIMESERIES, "parquet", embedded
    if source.suffix == ".parquet" and source.is_file():
        return source, "parquet", None
    if source.suffix == ".rows" and source.is_file():  # a live side's journal
        return source, "journal", JournalSource(source).meta.get("mmtele_scenario")
    raise BagError(f"{str(source)!r} is neither a ROS 2 bag folder (with metadata.yaml), a "
                   "run folder, a Parquet time series nor a live side's journal (.rows)")


def _measurements(source: Path, kind: str, dt: float, topic_map: dict[str, str] | None,
                  finger_axis: str, column_map: dict[str, str] | None
                  ) -> tuple[Any, list[str], list[str]]:
    """The robot side's inputs from a recording of ``kind`` on the tick grid ``dt`` [s]:
    ``(y, notes, files skipped)``."""
    from mmtele.analysis.source import JournalSource
    from mmtele.bag.reader import read_bag, resample
    from mmtele.bag.table import read_table
    from mmtele.replay.replayer import measured_from_record

    if kind == "bag":
        topics, _, skipped = read_bag(source, topic_map, finger_axis)
        return resample(topics, dt), [], skipped
    if kind == "parquet":
        y, notes = read_table(source, dt, column_map)
        return y, notes, []
    return measured_from_record(JournalSource(source).load(_MEASURED), _MEASURED), [], []


def _from_onset(y: Any, dt: float, notes: list[str], source: Path) -> tuple[Any, Any, int]:
    """The measurements ``y`` from the recording's contact onset, its phases
    (:func:`mmtele.bag.phases.find_phases`) and the tick from the onset at which the inertial
    estimator starts (the lift-off); what it did goes to ``notes``, and what the data say
    against mmtele's conventions is warned."""
    from mmtele.bag.conventions import check_conventions
    from mmtele.bag.messages import BagError
    from mmtele.bag.phases import find_phases

    phases = find_phases(y, dt)
    k0 = int(round(phases.start_s / dt))
    k_inertial = int(round((phases.inertial_start_s - phases.start_s) / dt))
    if k0:
        notes.append(f"started at the contact onset, {phases.start_s:.3f} s into the "
                     "recording: the flexible estimator sees the closing ramp; times count from "
                     "the onset")
        y = y[k0:]
    if k_inertial:
        notes.append(f"the inertial estimator starts at the lift-off, {k_inertial * dt:.3f} s "
                     "after the onset: the support phase before it bears the object")
    if y.shape[0] < 2:
        raise BagError(f"{str(source)!r} holds fewer than two ticks after its contact onset")
    for text in check_conventions(y, dt):
        warnings.warn(text, stacklevel=3)
    return y, phases, k_inertial


def _phase_notes(phases: Any) -> dict[str, Any]:
    """The phases found in a recording, for its metrics."""
    return {"phases": phases.as_dict(), "start_s": phases.start_s,
            "inertial_start_s": phases.inertial_start_s}


def _replay_scenario(scenario: str | None, embedded: Any, source: Path,
                     overrides: list[str] | None) -> Scenario:
    """The replay's scenario: ``scenario`` if given, else the one the recording carries, else
    ``paper``; ``overrides`` on top."""
    from mmtele.scenario import load_scenario

    if scenario is not None:
        return load_scenario(scenario, overrides)
    if embedded is not None:
        return _embedded_scenario(embedded, source, overrides)
    return load_scenario("paper", overrides)


def _replay_beside(y: Any, sc: Scenario, k_inertial: int, folder: Any,
                   run_dir: Path) -> dict[str, Any]:
    """The estimators beside (``estimation.beside``), over the same samples, into the run
    folder; their counters (empty without them)."""
    from mmtele.replay.beside import BORROWED
    from mmtele.replay.replayer import replay

    second_sc = sc.beside()
    second_counters: dict[str, Any] = {}
    if second_sc is not None:
        folder.add(BESIDE, BESIDE_FIGURE)
        folder.write()
        _write_series(run_dir / BESIDE, replay(y, second_sc, second_counters, k_inertial),
                      tuple(c for c in COLUMNS_T if c not in BORROWED))
    return second_counters


def replay_into(source: Path, out_dir: Path, scenario: str | None = None,
                overrides: list[str] | None = None, topic_map: dict[str, str] | None = None,
                finger_axis: str = "y", report: bool = True,
                force: bool = False, column_map: dict[str, str] | None = None,
                wrist_force: str = "object", finger_side: str = "plus-y",
                ) -> tuple[dict[str, Any], Path]:
    """Replay a recording (a bag folder, a run folder, a Parquet file or a live side's journal)
    through the robot side and write a run folder like a simulated run's; returns
    ``(metrics, run_dir)``.

    The scenario (the robot side's filters and estimators, the tick) is ``scenario`` if given,
    else the one the recording carries, else ``paper``; ``overrides`` apply on top. Everything is
    read and checked before the folder is claimed.

    The recording is brought into mmtele's conventions (``wrist_force``, ``finger_side``:
    :mod:`mmtele.bag.conventions`), which its data are checked against, and its phases are
    found in it (:mod:`mmtele.bag.phases`): the replay starts at a lift-off, ``w0`` comes from
    a contact onset where the scenario gives none, and unless the scenario came with the
    recording (its own clock), the analysis windows run from the phases, not from a scenario's
    clock."""
    import numpy as np

    from mmtele.analysis.claims import conclude
    from mmtele.analysis.limits import check_analysable
    from mmtele.analysis.source import ParquetSource
    from mmtele.analysis.summary import compute_metrics
    from mmtele.analysis.timeseries import write_metrics, write_scenario
    from mmtele.bag.conventions import apply_conventions
    from mmtele.bag.messages import BagError
    from mmtele.replay.replayer import replay

    source, kind, embedded = _recording(Path(source))
    run_dir = Path(out_dir)
    sc = _replay_scenario(scenario, embedded, source, overrides)
    y, notes, skipped = _measurements(source, kind, sc.dt, topic_map, finger_axis, column_map)
    if y.shape[0] < 2:
        raise BagError(f"{str(source)!r} holds fewer than two ticks of measurements")
    y = apply_conventions(y, wrist_force, finger_side)
    y, phases, k_inertial = _from_onset(y, sc.dt, notes, source)
    own_clock = embedded is not None and scenario is None
    sc, more = _fit_to_recording(sc, phases, y.shape[0], own_clock, overrides or [])
    notes += more
    check_analysable(sc)
    folder = claim(run_dir, "replay", sc.name, sc.seed, force)
    folder.add(SCENARIO, TIMESERIES, METRICS, *(FIGURES if report else ()))
    folder.write()
    with _incomplete_on_failure(folder, run_dir):
        counters: dict[str, Any] = {}
        print(f"mmtele: read {y.shape[0]} ticks from {source}; now the estimators over every "
              "tick, then the analysis (a 150 s recording takes some 20 s here)",
              file=sys.stderr, flush=True)
        rec = replay(y, sc, counters, k_inertial)
        write_scenario(run_dir / SCENARIO, sc)
        _write_series(run_dir / TIMESERIES, rec)
        del rec
        second_counters = _replay_beside(y, sc, k_inertial, folder, run_dir)
        src = ParquetSource(run_dir / TIMESERIES)
        with warnings.catch_warnings():  # a recording has no truth: those metrics are NaN
            warnings.simplefilter("ignore", RuntimeWarning)
            excitation = _excitation(phases, own_clock)
            metrics = compute_metrics(src, None, sc, counters, excitation=excitation)
            second, bsrc = beside_metrics(sc, run_dir, src.n_rows, second_counters or None,
                                          excitation)
            if second is not None:
                metrics["beside"] = second
            metrics["replay"] = {"source": str(source), "kind": kind, "ticks": int(y.shape[0]),
                                 "missing_samples": int(np.isnan(y).sum()),
                                 "rejected_samples": counters["samples_rejected"]["total"],
                                 "skipped_files": skipped,
                                 "conventions": {"wrist_force": wrist_force,
                                                 "finger_side": finger_side},
                                 **_phase_notes(phases), "own_clock": own_clock,
                                 "excitation": excitation, "notes": notes}
            conclude(sc, metrics)
            write_metrics(run_dir / METRICS, metrics)
            if report:
                write_report(run_dir, src, None, sc, metrics, bsrc)
        folder.finish("complete")
    return metrics, run_dir


SETTLE_S = 5.0
"""A recording's analysis windows start this long [s] after the phase they follow, so that they
judge how the estimates follow the force, not how they leave their initial guess."""


def _fit_to_recording(sc: Scenario, phases: Any, n_ticks: int, own_clock: bool,
                      overrides: list[str]) -> tuple[Scenario, list[str]]:
    """The scenario cut to the recording's length; ``w0`` from the contact onset where the
    scenario gives none; and, for a recording that did not bring its scenario, the analysis
    windows from its phases (unless ``--set`` names them)."""
    from mmtele.analysis.limits import MAX_WINDOW_TICKS

    notes: list[str] = []
    T = n_ticks * sc.dt
    est = sc.estimation
    if est.flexible.width is None and phases.w0_m is not None and not own_clock:
        w0 = float(phases.w0_m)
        notes.append(f"w0 = {1e3 * w0:.2f} mm, the grip width at the contact onset found in the "
                     "recording")
        flex = est.flexible.model_copy(update={"width": w0})
        beside = est.beside
        if beside is not None and beside.flexible.width is None:
            beside = beside.model_copy(update={
                "flexible": beside.flexible.model_copy(update={"width": w0})})
        est = est.model_copy(update={"flexible": flex, "beside": beside})
    elif est.flexible.width is None and not own_clock:
        notes.append(f"w0 = {1e3 * sc.object.width:.2f} mm, the scenario's object.width: the "
                     "recording starts in contact, so it shows no onset (set "
                     "estimation.flexible.width to the object's measured width)")
    update: dict[str, Any] = {"duration": T, "estimation": est}
    if not own_clock:  # the scenario lends its robot side only; the recording is not its run
        update["description"] = (f"A recording replayed through the robot side (filters and "
                                 f"estimators) of scenario {sc.name}.")
    named = {o.split("=", 1)[0].strip() for o in overrides}
    if not own_clock and not any(k.startswith("analysis.") for k in named):
        span = MAX_WINDOW_TICKS * sc.dt
        motion = (phases.motion_s - phases.start_s) if phases.motion_s is not None else 0.0
        contact = max(0.0, (phases.contact_s or 0.0) - phases.start_s)
        a_i, a_f = min(motion + SETTLE_S, 0.5 * T), min(contact + SETTLE_S, 0.5 * T)
        inertial = {"from motion": (a_i, min(T, a_i + span))}
        flexible = {"in contact": (a_f, min(T, a_f + span))}
        update["analysis"] = sc.analysis.model_copy(update={
            "inertial_windows": inertial, "flexible_windows": flexible,
            "inertial_views": {}, "flexible_views": {}})
        notes.append(f"windows from the recording's phases, {SETTLE_S:g} s after each (the "
                     "estimators' start from their initial guess left out): inertial from "
                     f"{a_i:.2f} s (first motion {motion:.2f} s), flexible from {a_f:.2f} s "
                     f"(contact {contact:.2f} s)")
    return sc.model_copy(update=update), notes


def _excitation(phases: Any, own_clock: bool) -> dict[str, float] | None:
    """Where convergence is measured from, found in the recording (None: the scenario's)."""
    if own_clock:
        return None
    motion = (phases.motion_s - phases.start_s) if phases.motion_s is not None else 0.0
    contact = max(0.0, (phases.contact_s or 0.0) - phases.start_s)
    return {"motion": motion, "grip": contact}


def _write_series(path: Path, rec: Any, columns: tuple[str, ...] = COLUMNS_T) -> None:
    """A record in memory (every column) to a Parquet time series of ``columns``."""
    from mmtele.analysis.timeseries import TimeseriesWriter

    keep = None if columns == COLUMNS_T else [COLUMNS_T.index(c) for c in columns]
    writer = TimeseriesWriter(path, columns)
    for i in range(0, rec.shape[0], 10_000):
        block = rec[i:i + 10_000]
        writer.append(block if keep is None else block[:, keep])  # a copy only for a subset
    writer.close()


_MEASURED = tuple(["F1_meas", "w_meas"] + [f"{q}_{ax}_meas" for q in ("p_ee", "v_ee", "f_wrist")
                                           for ax in "xyz"])


def _read_bag_custom(bag: Path) -> dict[str, Any]:
    """A bag's ``custom_data`` from its metadata.yaml (empty if it has none)."""
    from mmtele.bag.messages import BagError
    from mmtele.errors import ScenarioError
    from mmtele.scenario import parse_yaml

    what = f"bag {str(bag)!r}: metadata.yaml"
    try:
        meta = parse_yaml((bag / "metadata.yaml").read_text(encoding="utf-8"), what)
    except (OSError, UnicodeDecodeError) as exc:
        raise BagError(f"{what} is damaged: {type(exc).__name__}") from None
    except ScenarioError as exc:
        raise BagError(str(exc)) from None
    info = meta.get("rosbag2_bagfile_information") if isinstance(meta, dict) else None
    if not isinstance(info, dict):
        raise BagError(f"bag {str(bag)!r}: metadata.yaml is not a rosbag2 metadata file")
    return dict(info.get("custom_data") or {})
