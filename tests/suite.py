"""The whole suite in two parts: ``python tests/suite.py [PYTEST ARGS]`` (``make test``).

0. First the compiled code the suite's runs share, the simulation's loop and the live sides'
   loops, loaded or compiled by two processes side by side (about a minute from an empty
   cache), so that the workers below find it in the cache instead of each compiling the same
   functions at once; numba's cache is not made for several processes writing one function.
1. Every test but those marked ``own_cores`` (:data:`conftest.OWN_CORES`), spread over worker
   processes by pytest-xdist, a file to a worker (``--dist loadfile``, so that a file's module
   fixtures run once). On two cores the suite took 10 min 53 s in one process.
2. The ``own_cores`` tests, one at a time. Each runs a side's real-time loop, which judges itself
   by its own clock and passes on a busy machine as well (``make test-busy`` runs both parts
   beside two busy processes); they run apart so that the workers' load is not what they test.

Each part prints its 25 slowest tests. The exit status is the first part's failure, else the
second's. Without pytest-xdist (a venv without the ``dev`` extra) the first part runs in one
process. Plain ``python -m pytest`` still runs everything in one process.
"""

from __future__ import annotations

import importlib.util
import subprocess
import sys
import time
from pathlib import Path


def _part(marks: str, extra: list[str], parallel: bool) -> tuple[int, float]:
    cmd = [sys.executable, "-m", "pytest", "-m", marks, *extra]
    if parallel and importlib.util.find_spec("xdist") is not None:
        cmd += ["-n", "auto", "--dist", "loadfile"]
    t0 = time.monotonic()
    code = subprocess.call(cmd)
    return (0 if code == 5 else code), time.monotonic() - t0  # 5: nothing collected


WARM = (
    "import sys, tempfile; from mmtele.cli import main; "
    "sys.exit(main(['run', sys.argv[1], '--record', 'none', '--no-report', '--no-progress', "
    "'--out', tempfile.mkdtemp(prefix='mmtele-warm-')]))",
    "from mmtele.runtime.sides import warm_up; from mmtele.scenario import load_scenario; "
    "warm_up(load_scenario('live'))",
)
"""The simulation's loop (a short run of ``tests/data/short.yaml``) and the live sides' loops."""


def _warm() -> float:
    t0 = time.monotonic()
    short = str(Path(__file__).resolve().parent / "data" / "short.yaml")
    procs = [subprocess.Popen([sys.executable, "-c", WARM[0], short]),
             subprocess.Popen([sys.executable, "-c", WARM[1]])]
    for p in procs:
        p.wait()  # a failure here fails again, and is reported, in the tests themselves
    return time.monotonic() - t0


def main(argv: list[str]) -> int:
    tw = _warm()
    a, ta = _part("not long and not own_cores", argv, parallel=True)
    b, tb = _part("own_cores and not long", argv, parallel=False)
    print(f"suite: {tw:.0f} s loading the compiled loops, {ta:.0f} s on workers "
          f"({'passed' if a == 0 else 'FAILED'}), {tb:.0f} s with the cores to themselves "
          f"({'passed' if b == 0 else 'FAILED'}), {tw + ta + tb:.0f} s in all", flush=True)
    return a or b


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
