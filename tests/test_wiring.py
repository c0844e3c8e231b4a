"""The simulation's loop is its wiring table: the block steps it calls, in order, are the table's
rows; and every function in the package takes at most twelve parameters."""

from __future__ import annotations

import ast
import inspect
from pathlib import Path

from mmtele.simulation import loop

SRC = Path(loop.__file__).resolve().parents[1]


def _calls_in_tick(fn: ast.FunctionDef) -> list[str]:
    tick = next(n for n in ast.walk(fn) if isinstance(n, ast.For))
    names = []
    for node in ast.walk(ast.Module(body=tick.body, type_ignores=[])):
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Name):
            names.append((node.lineno, node.col_offset, node.func.id))
    return [n for _, _, n in sorted(names)]


def test_the_loop_calls_the_wiring_table_in_its_order() -> None:
    tree = ast.parse(inspect.getsource(loop))
    fn = next(n for n in tree.body if isinstance(n, ast.FunctionDef) and n.name == "run_ticks")
    steps = [c for c in _calls_in_tick(fn) if not c.startswith("record_") and c != "range"]
    assert steps == [row[1] for row in loop.WIRING]


def test_no_function_takes_more_than_twelve_parameters() -> None:
    over = []
    for f in SRC.rglob("*.py"):
        for n in ast.walk(ast.parse(f.read_text(encoding="utf-8"))):
            if isinstance(n, ast.FunctionDef | ast.AsyncFunctionDef):
                a = n.args
                k = len(a.posonlyargs) + len(a.args) + len(a.kwonlyargs)
                if a.args and a.args[0].arg in ("self", "cls"):
                    k -= 1
                if k > 12:
                    over.append(f"{f.relative_to(SRC)}:{n.lineno} {n.name} ({k})")
    assert not over
