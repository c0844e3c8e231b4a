"""Percentages past +-1000 % that carry no "not meaningful" marker, in a metrics mapping or in
every ``metrics.json`` under some folders (the suite's own runs, a user's ``runs/``)::

    python tests/percentages.py runs /tmp/pytest-of-$USER

prints each file with such a figure and a count, and exits 1 if there is one.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

LIMIT = 1000.0


def _big(x: Any) -> bool:
    return isinstance(x, int | float) and not isinstance(x, bool) and abs(x) > LIMIT


def unmarked(node: Any, path: str = "") -> list[str]:
    """The dotted paths of the figures named ``*_pct`` (or inside a mapping or list so named)
    whose magnitude exceeds :data:`LIMIT`; a mapping's ``not_meaningful`` entry is skipped."""
    bad: list[str] = []
    if isinstance(node, dict):
        for k, v in node.items():
            here = f"{path}.{k}" if path else str(k)
            if k == "not_meaningful":
                continue
            if k.endswith("_pct") and _big(v):
                bad.append(here)
            elif k.endswith("_pct") and isinstance(v, dict):
                bad += [f"{here}.{s}" for s, x in v.items() if _big(x)]
            elif k.endswith("_pct") and isinstance(v, list):
                bad += [here for x in v if _big(x)]
            else:
                bad += unmarked(v, here)
    elif isinstance(node, list):
        for i, v in enumerate(node):
            bad += unmarked(v, f"{path}[{i}]")
    return bad


def main(folders: list[str]) -> int:
    n = found = 0
    for root in folders:
        for f in sorted(Path(root).rglob("metrics.json")):
            try:
                m = json.loads(f.read_text(encoding="utf-8"))
            except (OSError, ValueError):
                continue
            n += 1
            bad = unmarked(m)
            if bad:
                found += 1
                print(f"{f}: {', '.join(bad[:5])}")
    print(f"{n} metrics.json read, {found} with a percentage past {LIMIT:g} % and no marker")
    return 1 if found else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
