"""The README: its scenario example loads, its commands parse and name their extras, and the
wheel it installs carries the scenarios."""

from __future__ import annotations

import re
from pathlib import Path

import yaml

from mmtele.scenario import load_scenario

README = Path(__file__).resolve().parents[1] / "README.md"


def test_readme_scenario_example_loads(tmp_path: Path) -> None:
    blocks = re.findall(r"```yaml\n(.*?)```", README.read_text(encoding="utf-8"), re.S)
    assert blocks, "README has no yaml example"
    for i, block in enumerate(blocks):
        path = tmp_path / f"example{i}.yaml"
        path.write_text(block, encoding="utf-8")
        sc = load_scenario(path)
        assert sc.name == yaml.safe_load(block)["name"]


def _readme_commands() -> list[tuple[str, list[str]]]:
    """``(command line, extras)`` of every row of the README's command table."""
    rows = re.findall(r"^\| `(mmtele [^`]*|\.\.\. [^`]*)`[^|]*\| [^|]* \| ([a-z0-9`, -]*?) *\|$",
                      README.read_text(encoding="utf-8"), re.M)
    assert len(rows) >= 10, rows
    return [(line, sorted(re.findall(r"[a-z][a-z0-9-]*", extras))) for line, extras in rows]


def _concrete(line: str) -> list[str]:
    """A README command line as argv: its metavariables filled in, optional parts dropped."""
    line = line.split(" / ")[0]
    line = re.sub(r"\[--set [^\]]*\]", "--set seed=2", line)
    line = re.sub(r"\[--seeds N\]", "--seeds 2", line)
    line = re.sub(r"\[SCENARIO\]", "paper", line)
    line = re.sub(r"\[--out DIR\]", "--out DIR", line)
    return line.replace("RUN_DIR", "runs/paper").replace("PORT", "8765").split()[1:]


def test_every_readme_command_parses_and_names_its_extra() -> None:
    from mmtele.cli import build_parser
    from mmtele.extras import needed

    parser = build_parser()
    for line, extras in _readme_commands():
        argv = (["operator", "--foxglove", "8765"] if line.startswith("...")
                else _concrete(line))
        args = parser.parse_args(argv)  # every option the README shows exists
        bag = args.command == "replay" and "/bag" in args.source  # a bag not on this disk
        got = sorted({e for e, _ in needed(args)} | ({"bag"} if bag else set()))
        if line.startswith("..."):  # an option on a live side, which needs live besides
            assert got == sorted({*extras, "live"}), (line, got)
        else:
            assert got == extras, (line, got)


def test_make_run_installs_every_extra_the_readme_names() -> None:
    from mmtele.extras import EXTRAS

    make = (README.parent / "Makefile").read_text(encoding="utf-8")
    base = re.search(r"pip install --quiet -e '\.\[([a-z0-9,-]+)\]'", make)
    assert base is not None
    named = {extra for _, extras in _readme_commands() for extra in extras}
    assert named <= set(base.group(1).split(",")) and named <= set(EXTRAS)


def test_an_installed_wheel_carries_the_scenarios(tmp_path: Path) -> None:
    """``pip wheel .``, unpacked away from the clone: from another directory, ``paper`` is
    found among the wheel's own files, and the studies' specs are in it."""
    import subprocess
    import sys
    import zipfile

    root = README.parent
    r = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--quiet", "-w",
                        str(tmp_path / "w"), str(root)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    (wheel,) = (tmp_path / "w").glob("mmtele-*.whl")
    with zipfile.ZipFile(wheel) as z:
        shipped = {n for n in z.namelist() if n.startswith("mmtele/scenarios/")}
        specs = {n for n in z.namelist() if n.startswith("mmtele/studies/specs/")}
        z.extractall(tmp_path / "site")
    assert {f"mmtele/scenarios/{p.name}" for p in (root / "scenarios").glob("*.yaml")} == shipped
    assert specs == {"mmtele/studies/specs/estimators.yaml", "mmtele/studies/specs/delay.yaml"}
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    code = ("import mmtele.scenario as s; p = s.find_scenario('paper'); "
            "print(p); print(s.load_scenario('paper').name)")
    r = subprocess.run([sys.executable, "-c", code], cwd=elsewhere, capture_output=True,
                       text=True, env={"PYTHONPATH": str(tmp_path / "site"), "PATH": ""})
    assert r.returncode == 0, r.stderr
    found, name = r.stdout.split()
    assert Path(found).is_relative_to(tmp_path / "site") and name == "paper"


def test_the_readmes_column_count_and_the_documented_topics_are_the_codes() -> None:
    from mmtele.bag.messages import TOPIC_BY_NAME
    from mmtele.simulation.record import COLUMNS

    claimed = re.search(r"\((\d+) columns", README.read_text(encoding="utf-8"))
    assert claimed is not None and int(claimed.group(1)) == len(COLUMNS)
    runtime = (README.parent / "docs" / "runtime.md").read_text(encoding="utf-8")
    documented = set(re.findall(r"^\| `(/[A-Za-z_/]+)` \|", runtime, re.M))
    assert documented == set(TOPIC_BY_NAME)
