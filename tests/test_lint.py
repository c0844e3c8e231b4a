"""ruff passes on the whole tree: an undefined name hidden in a string annotation is a bug that
no other test would catch."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]


def test_ruff_is_clean() -> None:
    ruff = shutil.which("ruff") or str(Path(sys.executable).with_name("ruff"))
    if not Path(ruff).exists():
        pytest.skip("ruff is not installed (pip install -e '.[dev]')")
    out = subprocess.run([ruff, "check", "src", "tests", "benchmarks", "examples"], cwd=REPO,
                         capture_output=True, text=True, timeout=120, check=False)
    assert out.returncode == 0, out.stdout + out.stderr


def _lint_imports() -> str:
    exe = shutil.which("lint-imports") or str(Path(sys.executable).with_name("lint-imports"))
    if not Path(exe).exists():
        pytest.skip("import-linter is not installed (pip install -e '.[dev]')")
    return exe


def test_the_layers_contract_holds() -> None:
    out = subprocess.run([_lint_imports(), "--no-cache"], cwd=REPO, capture_output=True,
                         text=True, timeout=120, check=False)
    assert out.returncode == 0, out.stdout + out.stderr
    assert "1 kept, 0 broken" in out.stdout


def test_the_layers_contract_fails_on_an_import_that_runs_back_up(tmp_path: Path) -> None:
    # a copy of the package in which the physical models import the command line
    shutil.copytree(REPO / "src" / "mmtele", tmp_path / "mmtele",
                    ignore=shutil.ignore_patterns("__pycache__"))
    contact = tmp_path / "mmtele" / "models" / "contact.py"
    contact.write_text(contact.read_text() + "\nimport mmtele.cli  # noqa: E402, F401\n")
    shutil.copy(REPO / "pyproject.toml", tmp_path / "pyproject.toml")
    env = {**os.environ, "PYTHONPATH": str(tmp_path)}
    out = subprocess.run([_lint_imports(), "--no-cache"], cwd=tmp_path, env=env,
                         capture_output=True, text=True, timeout=120, check=False)
    assert out.returncode != 0, out.stdout
    assert "mmtele.models.contact -> mmtele.cli" in out.stdout, out.stdout


def test_the_architecture_page_gives_the_contracts_layers() -> None:
    import re
    import tomllib

    layers = tomllib.loads((REPO / "pyproject.toml").read_text())["tool"]["importlinter"][
        "contracts"][0]["layers"]
    want = [sorted(m.strip().removeprefix("mmtele.") for m in layer.split("|"))
            for layer in layers]
    page = (REPO / "docs" / "architecture.md").read_text()
    rows = re.findall(r"^\| (\d+) \| ((?:`[a-z_0-9]+`(?:, )?)+) \|$", page, flags=re.M)
    got = [sorted(re.findall(r"`([a-z_0-9]+)`", mods)) for _, mods in rows]
    assert [int(n) for n, _ in rows] == list(range(len(layers), 0, -1))
    assert got == want


def test_master_and_slave_are_only_the_old_names_aliases() -> None:
    """The rename to robot/operator is whole: the old words appear only where an old name is
    still accepted (the scenario keys', the columns' and the CLI's alias tables)."""
    import re

    allowed = {"scenario/loading.py", "record.py", "cli.py", "extras.py"}
    found = []
    for path in sorted((REPO / "src" / "mmtele").rglob("*")):
        if path.suffix not in (".py", ".yaml") or "__pycache__" in path.parts:
            continue
        rel = path.relative_to(REPO / "src" / "mmtele").as_posix()
        for i, line in enumerate(path.read_text(encoding="utf-8").splitlines(), start=1):
            if re.search(r"master|slave", line, flags=re.I) and (
                    rel not in allowed or not re.search(r"alias|rename|_master\b", line,
                                                        flags=re.I)):
                found.append(f"{rel}:{i}: {line.strip()}")
    assert found == []
