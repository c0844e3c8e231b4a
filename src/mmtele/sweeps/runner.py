"""A sweep's runs on ``dask.distributed``: each run a task, resumable, into one table.

**Where it runs.** By default a ``LocalCluster`` with one single-threaded worker process per
core (``--workers N`` for another count); ``--scheduler ADDRESS`` uses a running cluster
(``dask scheduler`` and ``dask worker`` on several machines, or dask-jobqueue on SLURM). Each
task runs one scenario as ``mmtele run`` does (:func:`mmtele.runs.execute`), in the worker's own
process rather than a child (the compiled code is loaded once per worker; a child would load it
again for every run): its record streams to Parquet piece by piece and is read back by block
for the metrics, so a worker's memory does not grow with the run's length or with the number of
runs. The task returns the run's metrics.

**Compiled code.** The compiled steps are cached on disk per source version
(:mod:`mmtele.compiled_cache`, under ``~/.cache/mmtele``): before the first task one worker per
machine runs :func:`warm` (it loads or compiles), then every other worker, which loads what the
first wrote (:func:`warm_workers`), so no run's time includes the compiler. On a cluster each
machine compiles once, or all share the cache if ``NUMBA_CACHE_DIR`` points to a shared folder.

**Failures.** A worker that dies loses only the run it was doing: the scheduler gives that task
to another worker (Dask's ``allowed-failures``, 3 by default, per task). A run that raises is
recorded as failed, with its error, and counted; the sweep goes on.

**Resume.** Each finished run writes ``done/<key>.json`` (its swept values, seed and metrics)
under the sweep's folder, atomically, before it counts as done. A second invocation of the same
spec skips every run whose key is there and ran (a failed run runs again); an interrupted
sweep resumes where it stopped. The table (``results.parquet``) is rebuilt from ``done/`` at
the end of every invocation.

**What is kept** per run (``--keep``): ``none`` (the default: only its row), ``metrics`` (its
folder with ``metrics.json`` and the scenario), ``full`` (its folder as ``mmtele run`` leaves
it, with the time series and the report).
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from mmtele.sweeps.spec import Run, SweepError, SweepSpec, expand

KEEP = ("none", "metrics", "full")


def warm() -> str:
    """Load (or compile) the compiled steps in this worker; returns its pid."""
    import warnings

    from mmtele.runtime.sides import warm_up  # noqa: F401 - imports the compiled blocks
    from mmtele.scenario import load_scenario
    from mmtele.simulation import build

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # a run shorter than its protocol, on purpose
        build(load_scenario("paper", ["duration=0.05"])).run()
    return str(os.getpid())


def warm_workers(client: Any) -> int:
    """:func:`warm` on one worker of each host, then on all the others at once; returns the
    workers' count. On one machine the first compiles (from an empty cache) and the rest load
    what it wrote: run on all at once, every worker compiled the same functions side by side,
    each with its compiler's memory, and numba's cache is not made for writers side by side.
    Two workers on this 2-core machine, empty cache: 100.4 and 106.1 s, one compile and a 2.4 s
    load; all at once 89.8 s and two compiles: 10-16 s more, for half the compiling."""
    from urllib.parse import urlparse

    workers = list(client.scheduler_info()["workers"])
    first: dict[str, str] = {}
    for addr in workers:
        first.setdefault(urlparse(addr).hostname or addr, addr)
    client.run(warm, workers=list(first.values()))
    rest = [w for w in workers if w not in first.values()]
    if rest:
        client.run(warm, workers=rest)
    return len(workers)


def run_one(run: dict[str, Any], root: str, keep: str) -> dict[str, Any]:
    """One run (a task on a worker): its metrics (or its task's figures), or its error."""
    from mmtele.runs import execute
    from mmtele.scenario import scenario_from_dict

    sc = scenario_from_dict(run["scenario"], f"sweep run {run['key']}")
    t0 = time.perf_counter()
    task = run.get("task", "metrics")
    if task != "metrics":
        from mmtele.sweeps.tasks import task_function

        try:
            figures = task_function(task)(sc, run.get("values", {}))
            return {"ok": True, "metrics": figures, "wall_s": time.perf_counter() - t0,
                    "worker": os.getpid()}
        except Exception as exc:  # noqa: BLE001 - a failed run is recorded, the sweep goes on
            return _failed(exc, t0)
    out = Path(root) / "runs" / run["key"] if keep != "none" else \
        Path(tempfile.mkdtemp(prefix=f"mmtele-sweep-{run['key']}-"))
    try:
        metrics, _ = execute(sc, out, report=keep == "full",
                             record="full" if keep == "full" else "none", force=True,
                             in_process=True)
        return {"ok": True, "metrics": metrics, "wall_s": time.perf_counter() - t0,
                "worker": os.getpid()}
    except Exception as exc:  # noqa: BLE001 - a failed run is recorded, the sweep goes on
        return _failed(exc, t0)
    finally:
        if keep == "none":
            shutil.rmtree(out, ignore_errors=True)


def _failed(exc: Exception, t0: float) -> dict[str, Any]:
    """The record of a run that raised."""
    return {"ok": False, "error": f"{type(exc).__name__}: {exc}",
            "wall_s": time.perf_counter() - t0, "worker": os.getpid()}


def _payload(r: Run) -> dict[str, Any]:
    return {"key": r.key, "scenario": r.scenario, "task": r.task, "values": r.values}


def _record(p: Path) -> dict[str, Any] | None:
    """A run's record, or None if there is none or it cannot be read (a damaged one)."""
    try:
        d = json.loads(p.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return d if isinstance(d, dict) else None


def _write_done(done: Path, run: Run, result: dict[str, Any]) -> None:
    tmp = done / f".{run.key}.tmp"
    tmp.write_text(json.dumps({"key": run.key, "index": run.index, "values": run.values,
                               "seed": run.seed, **result}, default=float), encoding="utf-8")
    os.replace(tmp, done / f"{run.key}.json")


def _client(scheduler: str | None, workers: int | None) -> Any:
    from mmtele.extras import require

    require("sweep", "mmtele sweep")
    from dask.distributed import Client, LocalCluster

    if scheduler is not None:
        return Client(scheduler, timeout="30s")
    n = workers or os.cpu_count() or 1
    cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                           dashboard_address=None, host="127.0.0.1")
    return Client(cluster)


def run_sweep(spec: SweepSpec, out: Path, keep: str = "none", scheduler: str | None = None,
              workers: int | None = None, progress: bool = True,
              client: Any = None, results: bool = True) -> dict[str, Any]:
    """Run every run of ``spec`` not yet done under ``out``; write the table and the report
    (unless ``results`` is false: a study writes its own); return counts and the runs
    (``counts["run_list"]``, in the spec's order)."""
    from mmtele.sweeps.results import write_results

    if keep not in KEEP:
        raise SweepError(f"--keep must be one of {', '.join(KEEP)}")
    runs = expand(spec, f"sweep {spec.name}")
    done = out / "done"
    try:
        done.mkdir(parents=True, exist_ok=True)
        (out / "spec.json").write_text(spec.model_dump_json(by_alias=True, indent=1),
                                       encoding="utf-8")
    except OSError as exc:
        raise SweepError(f"cannot write the sweep's folder {str(out)!r}: "
                         f"{exc.strerror}") from None
    # a damaged record runs again, and so does a failed run (its cause may have been the host)
    have = {p.stem for p in done.glob("*.json") if (_record(p) or {}).get("ok") is True}
    todo = [r for r in runs if r.key not in have]
    counts: dict[str, Any] = {"runs": len(runs), "skipped": len(runs) - len(todo),
                              "completed": 0, "failed": 0}
    if todo:
        own = client is None
        client = client or _client(scheduler, workers)
        try:
            counts["workers"] = warm_workers(client)
            _run_all(client, todo, out, keep, done, counts, progress)
        finally:
            if own:
                client.close()
                cluster = getattr(client, "cluster", None)
                if cluster is not None:
                    cluster.close()
    if results:
        write_results(out, runs)
    counts["run_list"] = runs
    return counts


def read_done(out: Path, runs: list[Run]) -> list[dict[str, Any]]:
    """The records of ``runs`` under ``out`` (``{key, values, seed, ok, metrics|error}``), in
    order; a run not done (or whose record is damaged) has none."""
    records = (_record(out / "done" / f"{r.key}.json") for r in runs)
    return [d for d in records if d is not None]


def _run_all(client: Any, todo: list[Run], out: Path, keep: str, done: Path,
             counts: dict[str, Any], progress: bool) -> None:
    from dask.distributed import as_completed
    from tqdm import tqdm

    futures = {}
    for r in todo:
        f = client.submit(run_one, _payload(r), str(out), keep,
                          key=f"mmtele-run-{r.key}", pure=False)
        futures[f] = r
    bar = tqdm(total=len(todo), unit="run", disable=not progress, dynamic_ncols=True)
    try:
        for f in as_completed(futures):
            r = futures.pop(f)
            try:
                result = f.result()
            except Exception as exc:  # noqa: BLE001 - e.g. a task whose workers all died
                result = {"ok": False, "error": f"{type(exc).__name__}: {exc}"}
            _write_done(done, r, result)
            counts["completed" if result.get("ok") else "failed"] += 1
            bar.set_postfix(completed=counts["completed"], failed=counts["failed"])
            bar.update(1)
    finally:
        bar.close()
        for f in futures:
            f.cancel()


def sequential(spec: SweepSpec, out: Path, keep: str = "none",
               progress: Callable[[str], None] | None = None) -> dict[str, Any]:
    """The same runs in this process, one after another (the baseline the tests and the
    benchmark compare with)."""
    from mmtele.sweeps.results import write_results

    runs = expand(spec, f"sweep {spec.name}")
    done = out / "done"
    done.mkdir(parents=True, exist_ok=True)
    for r in runs:
        _write_done(done, r, run_one(_payload(r), str(out), keep))
        if progress is not None:
            progress(r.key)
    write_results(out, runs)
    return {"runs": len(runs)}


__all__ = ["KEEP", "read_done", "run_one", "run_sweep", "sequential", "warm", "warm_workers"]
