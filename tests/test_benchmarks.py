"""The benchmark script runs (a smoke run: it asserts nothing about speed)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

BENCH = Path(__file__).resolve().parents[1] / "benchmarks" / "run.py"


def test_benchmarks_run_quick(tmp_path: Path) -> None:
    out = subprocess.run([sys.executable, str(BENCH), "--quick", "--json",
                          str(tmp_path / "b.json")], capture_output=True, text=True,
                         timeout=600, check=False)
    assert out.returncode == 0, out.stderr
    figures = json.loads((tmp_path / "b.json").read_text())
    assert set(figures) == {"rls_us", "estimator_us", "tick_us", "simulator", "bag_us", "mujoco"}
    assert "padasip FilterRLS.adapt" in out.stdout
