"""A live robot side keeps the object it starts with, so a scenario whose simulated object changes
during the run (``paper-stiffness-step``) is refused live, in one line, before a key is made or
a folder claimed; with its changes dropped it is accepted."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

EXE = [sys.executable, "-m", "mmtele.cli"]


@pytest.mark.parametrize("command", ["robot", "teleop"])
def test_a_live_run_of_a_changing_object_is_refused_in_one_line(command: str,
                                                                tmp_path: Path) -> None:
    out = tmp_path / "run"
    r = subprocess.run([*EXE, command, "paper-stiffness-step", "--duration", "1", "--out",
                        str(out)], capture_output=True, text=True, timeout=120)
    assert r.returncode == 2
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and "object.changes (at 75 s) is simulation only" in lines[0], lines
    assert "Traceback" not in r.stderr and not out.exists()


def test_the_same_scenario_without_its_changes_is_not_refused() -> None:
    from mmtele.runtime.commands import refuse_object_changes
    from mmtele.scenario import load_scenario

    refuse_object_changes(load_scenario("paper-stiffness-step", ["object.changes=[]"]))
    with pytest.raises(Exception, match="simulation only"):
        refuse_object_changes(load_scenario("paper-stiffness-step"))
