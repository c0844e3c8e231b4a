"""What running a sweep on Dask costs and gains, measured in one run:

- **scaling**: the same 40-run sweep (the paper scenario, ``--duration`` s each, 40 seeds) on a
  local cluster of one worker and of two, timed from the first submission to the last result
  (each cluster started and its workers warmed first). The ratio's target is at least 1.7x on
  two cores.
- **overhead**: one run of the whole 150 s paper scenario, in this process
  (:func:`mmtele.sweeps.runner.run_one`, the loop a sweep without Dask would be) and as a task on
  a one-worker cluster, alternated ``--repeat`` times; the figure is the median of the Dask
  task's time over the in-process time, minus one. The target is at most 5 %.
- **memory**: the one worker's peak resident memory after the first 8 runs of the 40 and after
  all 40: it must not grow with the number of runs.

    python benchmarks/sweep_scaling.py [--duration 30] [--repeat 3] [--json FILE]
"""

from __future__ import annotations

import argparse
import json
import resource
import tempfile
import time
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from mmtele.sweeps.runner import run_one, warm
from mmtele.sweeps.spec import SweepSpec, expand


def _peak_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def _cluster(n: int) -> Any:
    from dask.distributed import Client, LocalCluster

    cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                           dashboard_address=None, host="127.0.0.1")
    client = Client(cluster)
    client.run(warm)
    return client


def _sweep(client: Any, runs: list[Any], root: str) -> float:
    from dask.distributed import wait

    t0 = time.perf_counter()
    futs = [client.submit(run_one, {"key": r.key, "scenario": r.scenario}, root, "none",
                          pure=False) for r in runs]
    wait(futs)
    assert all(f.result()["ok"] for f in futs)
    return time.perf_counter() - t0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--duration", type=float, default=30.0)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--json", type=Path)
    args = ap.parse_args()
    warnings.simplefilter("ignore")
    root = tempfile.mkdtemp(prefix="mmtele-sweep-bench-")
    spec = SweepSpec.model_validate({"name": "bench", "base": "paper",
                                     "set": {"duration": args.duration}, "seeds": 40})
    runs = expand(spec)
    out: dict[str, Any] = {"runs": len(runs), "duration_s": args.duration}
    times = {}
    for n in (1, 2):
        client = _cluster(n)
        try:
            if n == 1:
                times[n] = _sweep(client, runs[:8], root)
                out["worker_peak_MB_after_8"] = max(client.run(_peak_mb).values())
                times[n] += _sweep(client, runs[8:], root)
                out["worker_peak_MB_after_40"] = max(client.run(_peak_mb).values())
            else:
                times[n] = _sweep(client, runs, root)
        finally:
            client.close()
            client.cluster.close()
    out["sweep_s"] = {"1 worker": times[1], "2 workers": times[2]}
    out["scaling"] = times[1] / times[2]
    print(f"40 runs of {args.duration:g} s: 1 worker {times[1]:.1f} s, 2 workers "
          f"{times[2]:.1f} s: {out['scaling']:.2f}x (target >= 1.7x)")
    print(f"one worker's peak memory: {out['worker_peak_MB_after_8']:.0f} MB after 8 runs, "
          f"{out['worker_peak_MB_after_40']:.0f} MB after 40")
    full = expand(SweepSpec.model_validate({"name": "full", "base": "paper"}))[0]
    task = {"key": full.key, "scenario": full.scenario}
    warm()
    client = _cluster(1)
    here, there = [], []
    try:
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            assert run_one(task, root, "none")["ok"]
            here.append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            assert client.submit(run_one, task, root, "none", pure=False).result()["ok"]
            there.append(time.perf_counter() - t0)
    finally:
        client.close()
        client.cluster.close()
    out["run_150s"] = {"in_process_s": here, "dask_s": there}
    out["overhead"] = float(np.median(there) / np.median(here) - 1.0)
    print(f"a 150 s run: {np.median(here):.2f} s in this process, {np.median(there):.2f} s as a "
          f"Dask task: overhead {100 * out['overhead']:+.1f} % (target <= 5 %)")
    if args.json:
        args.json.write_text(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
