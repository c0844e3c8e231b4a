"""Run a command while busy processes load the machine: ``python tests/under_load.py [-n N] --
CMD...`` starts N (default 2) CPU-bound processes, runs CMD, stops them, and exits with CMD's
status. ``make test-busy`` runs the whole suite this way: the live tests must pass on a machine
that other work keeps busy, judging by the sides' own clocks and counters."""

from __future__ import annotations

import argparse
import subprocess
import sys


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("-n", type=int, default=2, help="busy processes (default 2)")
    ap.add_argument("cmd", nargs=argparse.REMAINDER)
    args = ap.parse_args()
    cmd = args.cmd[1:] if args.cmd[:1] == ["--"] else args.cmd
    if not cmd:
        ap.error("give the command after --")
    busy = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(args.n)]
    try:
        return subprocess.call(cmd)
    finally:
        for p in busy:
            p.kill()
            p.wait()


if __name__ == "__main__":
    sys.exit(main())
