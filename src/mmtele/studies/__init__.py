"""Studies: many runs of the simulator, compared, and written to one report.

Each study is a sweep spec shipped in the package (``studies/specs/<name>.yaml``): its runs go to
Dask as any sweep's do (:mod:`mmtele.sweeps`), each computing the study's own figures (its
task, :mod:`mmtele.sweeps.tasks`); the study reads the records back and writes its report.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import yaml

from mmtele.sweeps.spec import Run, SweepSpec, expand, spec_from_dict


def shipped_spec(name: str) -> dict[str, Any]:
    """The study's spec as parsed YAML (a fresh copy, to select from)."""
    text = resources.files("mmtele.studies").joinpath(f"specs/{name}.yaml").read_text("utf-8")
    data: dict[str, Any] = yaml.safe_load(text)  # parsed afresh: the caller may change it
    return data


def part_of(data: dict[str, Any], name: str) -> dict[str, Any]:
    """The part ``name`` of a parsed spec."""
    return next(p for p in data["parts"] if p["name"] == name)


def case_scenario(study: str, part: str, case: str, index: int = 0) -> Any:
    """The scenario of one run of a shipped study (its ``index``-th in that case)."""
    from mmtele.scenario import scenario_from_dict

    data = shipped_spec(study)
    p = part_of(data, part)
    p["cases"] = {case: p["cases"][case]}
    data["parts"] = [p]
    run = expand(spec_from_dict(data, f"study {study}"), f"study {study}")[index]
    return scenario_from_dict(run.scenario, f"study {study}: {case}")


@dataclass(frozen=True)
class Where:
    """Where a study's runs go: a running scheduler's address, or a local cluster of
    ``workers`` processes (None: one per core), or an open ``client``; ``bar``: a progress bar
    over the runs."""

    scheduler: str | None = None
    workers: int | None = None
    client: Any = None
    bar: bool = False


def run_study_spec(spec: SweepSpec, out: Path, progress: Callable[[str], None] | None = None,
                   where: Where | None = None,
                   ) -> tuple[list[tuple[Run, dict[str, Any]]], dict[str, Any]]:
    """Run ``spec`` on Dask (``where``) into ``out``, resuming what is done there; every run
    with its figures, and what this invocation did (``runs``, ``ran``, ``done_before``, and
    ``runs_wall_s``: the runs' own time, summed, including those done before). A run that failed
    stops the study by name (its record says why; the next invocation runs it again)."""
    from mmtele.errors import MmteleError
    from mmtele.sweeps.runner import read_done, run_sweep

    w = where or Where()
    progress = progress or _quiet
    progress(f"{spec.name}: its runs on Dask "
             f"({'scheduler ' + w.scheduler if w.scheduler else 'a local cluster'})")
    counts = run_sweep(spec, out, keep="none", scheduler=w.scheduler, workers=w.workers,
                       progress=w.bar, client=w.client, results=False)
    runs: list[Run] = counts["run_list"]
    records = {d["key"]: d for d in read_done(out, runs)}
    failed = [(r, records.get(r.key, {})) for r in runs if not records.get(r.key, {}).get("ok")]
    if failed:
        r, d = failed[0]
        raise MmteleError(f"study {spec.name}: {len(failed)} of {len(runs)} runs failed; the "
                          f"first, {r.values} seed {r.seed}: {d.get('error', 'no record')}")
    progress(f"{counts['completed']} runs done, {counts['skipped']} done before")
    info = {"runs": len(runs), "ran": counts["completed"], "done_before": counts["skipped"],
            "runs_wall_s": float(sum(records[r.key].get("wall_s", 0.0) for r in runs))}
    return [(r, records[r.key]["metrics"]) for r in runs], info


def took(results: dict[str, Any]) -> str:
    """What a study's report says of its time: this invocation's, and its runs' own (a study
    that resumed ran only some of them, or none)."""
    info = results.get("runs")
    if not info:
        return f"The study took {results['wall_s']:.0f} s."
    before = (f", {info['done_before']} of them done before and taken from their records"
              if info["done_before"] else "")
    return (f"This invocation took {results['wall_s']:.0f} s for {info['runs']} runs{before}; "
            f"the runs took {info['runs_wall_s']:.0f} s of the workers' time in all.")


def _quiet(_msg: str) -> None:
    """A progress that says nothing (and shows no bar)."""


__all__ = ["Where", "case_scenario", "part_of", "run_study_spec", "shipped_spec", "took"]
