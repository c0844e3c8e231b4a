"""mmtele from Python (a notebook, a script): run a scenario, replay a recording, open a run.

::

    from mmtele import api

    run = api.run("paper", {"duration": 20}, out="runs/paper-20")  # as ``mmtele run``
    run.metrics["flexible"]["K_final"]                # metrics.json, a dict
    ts = run.series(["F1_meas", "K_hat"], start=2.0)  # NumPy structured array, a field a column
    df = run.dataframe(["F1_meas", "K_hat"])          # pandas: pip install 'mmtele[pandas]'
    again = api.replay(run.path)                      # the estimators over the run's record
    old = api.open_run("runs/paper")                  # any run folder mmtele wrote

:func:`run` and :func:`replay` do what ``mmtele run`` and ``mmtele replay`` do, with the same
files, checks and one-line errors; :func:`open_run` reads a folder already written (as
``mmtele report`` does, without recomputing anything). What a user can get wrong raises
:class:`~mmtele.errors.MmteleError` (a :class:`ScenarioError`, a :class:`LogFileError`, a
:class:`MissingExtraError`), never a traceback from deep inside. A column's name, unit and
meaning are ``docs/columns.md``'s (:data:`Run.units`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from mmtele.errors import LogFileError, ScenarioError

if TYPE_CHECKING:
    from pandas import DataFrame

    from mmtele.scenario import Scenario

Overrides = Sequence[str] | Mapping[str, Any] | None
"""``--set`` assignments: ``["duration=20", "robot.backend=mujoco"]``, or the same as a mapping
of dotted keys to values (``{"duration": 20}``), each value written as YAML reads it."""


def _assignments(overrides: Overrides) -> list[str]:
    import json

    if overrides is None:
        return []
    if isinstance(overrides, str):
        raise ScenarioError(f"overrides {overrides[:60]!r}: give a list of key=value or a "
                            "mapping of keys to values, not one string")
    if isinstance(overrides, Mapping):
        return [f"{k}={json.dumps(v)}" for k, v in overrides.items()]  # JSON is YAML
    return [str(a) for a in overrides]


class Run:
    """A run folder mmtele wrote (a run, a replay, a live side's report folder): its metrics,
    scenario and time series, read when asked for.

    ``path`` is the folder; ``kind`` and ``status`` are its manifest's (``run``/``replay``,
    ``complete``/``incomplete``; None for a folder without one)."""

    def __init__(self, path: Path | str) -> None:
        from mmtele.runfolder import manifest

        self.path = Path(path)
        if not self.path.is_dir():
            raise LogFileError(f"run folder {str(self.path)!r} does not exist")
        info = manifest(self.path) or {}
        self.kind: str | None = info.get("kind")
        self.status: str | None = info.get("status")
        self._metrics: dict[str, Any] | None = None
        self._scenario: Scenario | None = None

    def __repr__(self) -> str:
        return f"Run({str(self.path)!r}, kind={self.kind!r}, status={self.status!r})"

    @property
    def metrics(self) -> dict[str, Any]:
        """``metrics.json``: every metric of the run (``docs/design.md``'s "Metrics")."""
        from mmtele.analysis.timeseries import read_metrics
        from mmtele.runs import METRICS

        if self._metrics is None:
            self._metrics = read_metrics(self.path / METRICS)
        return self._metrics

    @property
    def scenario(self) -> Scenario:
        """The run's resolved scenario (``scenario.yaml``, every default filled in)."""
        from mmtele.analysis.timeseries import read_scenario
        from mmtele.runs import SCENARIO

        if self._scenario is None:
            self._scenario = read_scenario(self.path / SCENARIO)
        return self._scenario

    @property
    def columns(self) -> tuple[str, ...]:
        """The time series' columns, in the file's order."""
        from mmtele.analysis.export import series_source

        return series_source(self.path).columns

    @property
    def units(self) -> dict[str, str]:
        """Each column's unit ("" for a dimensionless one or one mmtele does not know)."""
        from mmtele.record import UNITS

        return {c: UNITS.get(c, "") for c in self.columns}

    @property
    def report(self) -> Path | None:
        """The run's ``report.html``, if it has one."""
        page = self.path / "report.html"
        return page if page.is_file() else None

    def series(self, columns: Sequence[str] | None = None, start: float | None = None,
               end: float | None = None) -> np.ndarray:
        """The time series as a NumPy structured array, one float64 field per column (``t`` [s]
        first, always), the rows of the ticks with ``start <= t < end`` [s] (the whole run if
        neither). A missing sample reads NaN. Raises :class:`LogFileError` for a column the run
        does not have or a window with no tick in it."""
        from mmtele.analysis.export import pick_columns, rows_in, series_source

        src = series_source(self.path)
        names = pick_columns(src, list(columns) if columns is not None else None)
        r0, r1 = rows_in(src, start, end)
        data = src.load(names, r0, r1)
        out = np.empty(data.shape[0], dtype=[(n, np.float64) for n in names])
        for i, n in enumerate(names):
            out[n] = data[:, i]
        return out

    def dataframe(self, columns: Sequence[str] | None = None, start: float | None = None,
                  end: float | None = None) -> DataFrame:
        """:meth:`series` as a pandas DataFrame, indexed by ``t`` [s], each column's unit in
        ``df.attrs["units"]``. Needs the ``pandas`` extra (``pip install 'mmtele[pandas]'``)."""
        from mmtele.extras import require

        require("pandas", "Run.dataframe")
        import pandas as pd

        ts = self.series(columns, start, end)
        names = ts.dtype.names or ()
        df = pd.DataFrame({n: ts[n] for n in names if n != "t"},
                          index=pd.Index(ts["t"], name="t"))
        df.attrs["units"] = {n: u for n, u in self.units.items() if n in names}
        return df


def run(scenario: str | Path, overrides: Overrides = None, out: Path | str | None = None,
        report: bool = True, force: bool = False, record: str = "full") -> Run:
    """Run ``scenario`` (a shipped name, or a YAML file) with ``overrides`` into ``out``
    (default ``runs/<name>``), as ``mmtele run`` does: the simulation in a child process, then
    the metrics and (with ``report``) the figures and ``report.html``. ``force`` replaces an
    earlier run's folder; ``record`` is ``full``, ``summary`` or ``none``
    (:func:`mmtele.runs.execute`). A missing extra is named before anything runs."""
    from mmtele.extras import require_backend
    from mmtele.runs import execute
    from mmtele.scenario import load_scenario

    sc = load_scenario(scenario, _assignments(overrides))
    require_backend(sc)
    folder = Path(out) if out is not None else Path("runs") / sc.name
    _, run_dir = execute(sc, folder, report=report, record=record, force=force)
    return Run(run_dir)


def replay(source: Path | str, out: Path | str | None = None, scenario: str | None = None,
           overrides: Overrides = None, report: bool = True, force: bool = False) -> Run:
    """Replay a recording (a run folder, a bag, a Parquet time series, a live side's journal)
    through the robot side's estimators into ``out`` (default ``runs/replay-<source>``), as
    ``mmtele replay`` does with its default conventions. ``scenario`` (default: the one the
    recording carries, else ``paper``) and ``overrides`` set the robot side."""
    from mmtele.runs import default_replay_folder, replay_into

    src = Path(source)
    folder = Path(out) if out is not None else default_replay_folder(src)
    _, run_dir = replay_into(src, folder, scenario=scenario, overrides=_assignments(overrides),
                             report=report, force=force)
    return Run(run_dir)


def open_run(folder: Path | str) -> Run:
    """An existing run folder, read when asked for (nothing is recomputed: ``mmtele report``
    does that)."""
    return Run(folder)


__all__ = ["Overrides", "Run", "open_run", "replay", "run"]
