"""The studies on Dask, one worker against two, as a user runs them: ``mmtele study NAME
--workers 1`` and ``--workers 2``, each into a fresh folder, timed from the command's start to its
end (the cluster's start, the workers' loading of the compiled code and the report included).
The two summaries must be the same; then the same study again into the second folder, which
runs nothing (resume).

    python benchmarks/study_scaling.py [--study estimators|delay|both] [--json FILE]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

EXE = [sys.executable, "-m", "mmtele.cli"]


def _study(name: str, workers: int, out: Path) -> tuple[float, list[str]]:
    t0 = time.perf_counter()
    r = subprocess.run([*EXE, "study", name, "--quiet", "--workers", str(workers),
                        "--out", str(out)], capture_output=True, text=True, check=True)
    wall = time.perf_counter() - t0
    table = [ln for ln in r.stdout.splitlines() if not ln.startswith("report:")]
    return wall, table


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--study", choices=["estimators", "delay", "both"], default="both")
    ap.add_argument("--json", type=Path)
    args = ap.parse_args()
    from mmtele.sweeps.runner import warm

    warm()  # compile here once, so that neither timing includes the compiler
    names = ["estimators", "delay"] if args.study == "both" else [args.study]
    out: dict[str, Any] = {}
    with tempfile.TemporaryDirectory(prefix="mmtele-study-bench-") as tmp:
        for name in names:
            one, t1 = _study(name, 1, Path(tmp) / f"{name}-1")
            two, t2 = _study(name, 2, Path(tmp) / f"{name}-2")
            again, _ = _study(name, 2, Path(tmp) / f"{name}-2")
            # the estimator study's summary ends with its wall time; the tables must agree
            same = [ln for ln in t1 if "took" not in ln] == [ln for ln in t2 if "took" not in ln]
            out[name] = {"one_worker_s": one, "two_workers_s": two, "ratio": one / two,
                         "again_s": again, "same_summary": same}
            print(f"mmtele study {name}: one worker {one:6.1f} s, two {two:6.1f} s: "
                  f"x{one / two:.2f}; again (nothing runs) {again:5.1f} s; "
                  f"summaries {'the same' if same else 'DIFFER'}")
    if args.json:
        args.json.write_text(json.dumps(out, indent=2) + "\n")
    return 0 if all(v["same_summary"] for v in out.values()) else 1


if __name__ == "__main__":
    sys.exit(main())
