"""Peak resident memory of ``mmtele run paper`` against its duration, and its disk per minute.

Each run is a subprocess; every 10 ms the script sums the resident memory of the process and all
its descendants from /proc (a child simulating beside a waiting parent counts as the sum of the
two), and keeps the largest sum. ``/usr/bin/time -v`` reports the largest single process
instead; both are printed. A run whose memory grew with its length would show it here::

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


def measure(cmd: list[str]) -> tuple[float, float, float]:
    """``(peak summed RSS [MB], wall [s], exit code)`` of ``cmd``."""
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    peak = 0
    while proc.poll() is None:
        peak = max(peak, sum(_rss(p) for p in _tree(proc.pid)))
        time.sleep(0.01)
    err = proc.stderr.read().decode(errors="replace") if proc.stderr else ""
    if proc.returncode:
        print(err, file=sys.stderr)
    return peak / 1e6, time.perf_counter() - t0, float(proc.returncode)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--durations", type=float, nargs="+", default=[150.0, 1200.0])
    args = ap.parse_args()
    exe = [sys.executable, "-m", "mmtele.cli", "run", "paper", "--no-progress"]
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for d in args.durations:
            out = Path(tmp) / f"d{d:g}"
            peak, wall, rc = measure([*exe, "--out", str(out), "--set", f"duration={d:g}"])
            ts = out / "timeseries.parquet"
            mb_min = ts.stat().st_size / 1e6 / (d / 60.0) if ts.is_file() else float("nan")
            rows.append((d, peak, wall, mb_min, rc))
    print(f"{'duration':>10s} {'peak RSS (tree)':>16s} {'wall':>8s} {'Parquet':>14s}")
    for d, peak, wall, mb_min, rc in rows:
        print(f"{d:8.0f} s {peak:13.0f} MB {wall:6.1f} s {mb_min:8.1f} MB/min"
              + ("" if rc == 0 else f"  (exit {rc:.0f})"))
    if len(rows) > 1:
        print(f"peak of the longest against the shortest: {rows[-1][1] / rows[0][1]:.3f}")


if __name__ == "__main__":
    main()
