"""The README's scenario example is a valid scenario."""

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
