"""A live run waits on its sides by their progress, not by the wall clock: a side slower than
real time is waited on for as long as its journal grows; one that stops growing is stopped and
reported in one sentence, never a ``TimeoutExpired`` traceback."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from mmtele.runtime.commands import wait_by_progress

WRITER = """
import sys, time
path, every, rows, then_hang = sys.argv[1], float(sys.argv[2]), int(sys.argv[3]), sys.argv[4]
for i in range(rows):
    with open(path, "ab") as f:
        f.write(b"x" * 8)
    time.sleep(every)
while then_hang == "hang":
    time.sleep(0.1)
"""


def _side(journal: Path, every: float, rows: int, hang: bool) -> subprocess.Popen[bytes]:
    return subprocess.Popen([sys.executable, "-c", WRITER, str(journal), str(every), str(rows),
                             "hang" if hang else "end"])


def test_a_slow_side_is_waited_on_and_a_stuck_one_is_stopped_and_said(tmp_path: Path) -> None:
    slow = _side(tmp_path / "robot.rows", 0.3, 12, hang=False)  # 3.6 s: longer than the stall
    stuck = _side(tmp_path / "operator.rows", 0.1, 3, hang=True)  # then never again
    said = wait_by_progress({"robot": slow, "operator": stuck},
                            {"robot": tmp_path / "robot.rows",
                             "operator": tmp_path / "operator.rows"},
                            lead=0.0, stall=1.5, poll=0.1)
    assert slow.returncode == 0 and (tmp_path / "robot.rows").stat().st_size == 12 * 8
    assert stuck.returncode != 0  # stopped
    assert len(said) == 1 and said[0].startswith("the operator side made no progress for")
    assert "stopped growing" in said[0]
