"""The examples run as a user would run them, with plotting off."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


@pytest.mark.parametrize("script, args, expect", [
    ("quickstart.py", ["--short"], "rendered from the estimators in front"),
    ("custom_object.py", [], "K: "),
])
def test_example_runs(script: str, args: list[str], expect: str) -> None:
    out = subprocess.run([sys.executable, str(EXAMPLES / script), *args], capture_output=True,
                         text=True, timeout=300, check=False)
    assert out.returncode == 0, out.stderr
    assert expect in out.stdout
