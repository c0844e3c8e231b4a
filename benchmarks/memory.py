"""Peak resident memory of ``mmtele run paper`` against its duration, and its disk per minute.

Each run is a subprocess; every 10 ms the script reads the resident memory of the process and all
its descendants from /proc and keeps three peaks:

- the tree's resident memory, summed (a child simulating beside a waiting parent counts as both);
- the largest single process, which is what ``/usr/bin/time -v`` reports;
- the tree's private memory (``RssAnon``), summed: what the run itself allocated.

Resident memory also counts the pages of shared libraries that the process has mapped, and how
many of those are resident depends on the kernel's page cache, not on mmtele: the same run
measured 326 MB (largest process) in a venv installed hours before and 399 MB right after
``pip install``, the whole difference being pages of llvmlite's 179 MB library. Private memory
was 171 MB in both. A run whose memory grew with its length would show in all three::

    python benchmarks/memory.py                   # 150 s and 1200 s
    python benchmarks/memory.py --durations 150 1200 7200
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

PAGE = os.sysconf("SC_PAGE_SIZE")


def _tree(pid: int) -> list[int]:
    """``pid`` and every descendant, from /proc's parent links."""
    children: dict[int, list[int]] = {}
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            with open(f"/proc/{entry}/stat", encoding="ascii", errors="replace") as fh:
                ppid = int(fh.read().rsplit(")", 1)[1].split()[1])
        except (OSError, IndexError, ValueError):
            continue
        children.setdefault(ppid, []).append(int(entry))
    out, todo = [], [pid]
    while todo:
        p = todo.pop()
        out.append(p)
        todo += children.get(p, [])
    return out


def _rss(pid: int) -> int:
    try:
        with open(f"/proc/{pid}/statm", encoding="ascii") as fh:
            return int(fh.read().split()[1]) * PAGE
    except (OSError, IndexError, ValueError):
        return 0


def _anon(pid: int) -> int:
    """Private resident memory of ``pid`` [bytes]: ``RssAnon`` of /proc/PID/status."""
    try:
        with open(f"/proc/{pid}/status", encoding="ascii", errors="replace") as fh:
            for line in fh:
                if line.startswith("RssAnon:"):
                    return int(line.split()[1]) * 1024
    except (OSError, IndexError, ValueError):
        pass
    return 0


@dataclass(frozen=True)
class Peaks:
    """Peaks of one command's process tree [MB], its wall time [s] and its exit code."""

    tree: float
    largest: float
    private: float
    wall: float
    returncode: int


def measure(cmd: list[str]) -> Peaks:
    """Run ``cmd``, sampling its process tree every 10 ms."""
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    tree = largest = private = 0
    while proc.poll() is None:
        pids = _tree(proc.pid)
        rss = [_rss(p) for p in pids]
        tree = max(tree, sum(rss))
        largest = max(largest, *rss)
        private = max(private, sum(_anon(p) for p in pids))
        time.sleep(0.01)
    err = proc.stderr.read().decode(errors="replace") if proc.stderr else ""
    if proc.returncode:
        print(err, file=sys.stderr)
    return Peaks(tree / 1e6, largest / 1e6, private / 1e6, time.perf_counter() - t0,
                 proc.returncode)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--durations", type=float, nargs="+", default=[150.0, 1200.0])
    args = ap.parse_args()
    exe = [sys.executable, "-m", "mmtele.cli", "run", "paper", "--no-progress"]
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for d in args.durations:
            out = Path(tmp) / f"d{d:g}"
            peaks = measure([*exe, "--out", str(out), "--set", f"duration={d:g}"])
            ts = out / "timeseries.parquet"
            mb_min = ts.stat().st_size / 1e6 / (d / 60.0) if ts.is_file() else float("nan")
            rows.append((d, peaks, mb_min))
    print(f"{'duration':>10s} {'RSS (tree)':>11s} {'RSS (largest)':>14s} {'private (tree)':>15s}"
          f" {'wall':>8s} {'Parquet':>14s}")
    for d, pk, mb_min in rows:
        print(f"{d:8.0f} s {pk.tree:8.0f} MB {pk.largest:11.0f} MB {pk.private:12.0f} MB"
              f" {pk.wall:6.1f} s {mb_min:8.1f} MB/min"
              + ("" if pk.returncode == 0 else f"  (exit {pk.returncode})"))
    if len(rows) > 1:
        a, b = rows[0][1], rows[-1][1]
        print(f"longest against shortest: RSS (tree) {b.tree / a.tree:.3f},"
              f" private (tree) {b.private / a.private:.3f}")


if __name__ == "__main__":
    main()
