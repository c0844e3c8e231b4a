"""Every bad input a user can give gets exit code 2 and one line that names it, never a traceback,
and leaves no folder that claims success.

The table below lists them: scenario files, ``--set`` values, recordings (bags, journals, Parquet
files), run folders and command-line values. Each case writes what it needs into a temporary
folder, runs the command line in this process, and checks the exit code, the one line of
stderr (argparse's own errors print their usage line before it), and that no manifest in the
output folder says "complete".
"""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from mmtele.cli import main

Case = tuple[str, Callable[[Path], list[str]], str]


def _file(name: str, data: bytes | str) -> Callable[[Path], Path]:
    def make(tmp: Path) -> Path:
        p = tmp / name
        p.write_bytes(data if isinstance(data, bytes) else data.encode())
        return p
    return make


def _run(data: bytes | str, *extra: str) -> Callable[[Path], list[str]]:
    """``mmtele run`` of a scenario file holding ``data``."""
    def args(tmp: Path) -> list[str]:
        return ["run", str(_file("s.yaml", data)(tmp)), "--out", str(tmp / "out"),
                "--no-progress", *extra]
    return args


def _set(*assignments: str) -> Callable[[Path], list[str]]:
    def args(tmp: Path) -> list[str]:
        return ["run", "paper", "--out", str(tmp / "out"), "--no-progress",
                *sum((["--set", a] for a in assignments), [])]
    return args


def _bag(meta: bytes | str) -> Callable[[Path], list[str]]:
    def args(tmp: Path) -> list[str]:
        (tmp / "bag").mkdir()
        _file("bag/metadata.yaml", meta)(tmp)
        return ["replay", str(tmp / "bag"), "--out", str(tmp / "out"), "--no-report"]
    return args


def _journal(header: bytes | str | None, rows: bytes | None = None) -> Callable[[Path],
                                                                                list[str]]:
    def args(tmp: Path) -> list[str]:
        from mmtele.record import COLUMNS

        h = header if header is not None else json.dumps(
            {"format": "float64-le rows", "columns": list(COLUMNS)[:-1], "meta": {}})
        _file("side.rows.json", h)(tmp)
        if rows is None:  # 112-column rows under a header of 111
            good = np.full((2000, len(COLUMNS)), np.nan)
            good[:, 0] = np.arange(2000) * 1e-3
            data = good.astype("<f8").tobytes()
        else:
            data = rows
        _file("side.rows", data)(tmp)
        return ["replay", str(tmp / "side.rows"), "--out", str(tmp / "out"), "--no-report"]
    return args


def _parquet(table: Callable[[], pa.Table] | None, raw: bytes | None = None
             ) -> Callable[[Path], list[str]]:
    def args(tmp: Path) -> list[str]:
        path = tmp / "rec.parquet"
        if table is not None:
            pq.write_table(table(), path)
        else:
            path.write_bytes(raw or b"")
        return ["replay", str(path), "--out", str(tmp / "out"), "--no-report"]
    return args


def _strings() -> pa.Table:
    return pa.table({"t": [0.0, 0.001], "phase": ["grip", "lift"]})


def _lists() -> pa.Table:
    from mmtele.bag.table import MEASURED

    cols: dict[str, list] = {"t": [0.0, 0.001], **{c: [0.0, 0.0] for c in MEASURED}}
    cols["F1_meas"] = [[1.0], [2.0]]
    return pa.table(cols)


def _with(make: Callable[[Path], list[str]], *extra: str) -> Callable[[Path], list[str]]:
    def args(tmp: Path) -> list[str]:
        return [*make(tmp), *extra]
    return args


def _no_t() -> pa.Table:
    return pa.table({"time": [0.0, 0.001], "F1_meas": [1.0, 2.0]})


def _with_user_file(tmp: Path) -> list[str]:
    (tmp / "out").mkdir()
    (tmp / "out" / "notes.txt").write_text("mine")
    return ["run", "paper", "--out", str(tmp / "out"), "--no-progress"]


def _onto_a_file(tmp: Path) -> list[str]:
    (tmp / "out").write_text("a file")
    return ["run", "paper", "--out", str(tmp / "out"), "--no-progress"]


def _previous_run(tmp: Path) -> list[str]:
    (tmp / "out").mkdir()
    (tmp / "out" / "manifest.json").write_text(json.dumps(
        {"producer": "mmtele", "kind": "run", "scenario": "paper", "seed": 1,
         "status": "complete", "files": {}}))
    return ["run", "paper", "--out", str(tmp / "out"), "--no-progress"]


BOMB = "a: &a [x, x, x, x, x, x, x, x, x]\n" + "".join(
    f"{c}: &{c} [{', '.join(['*' + p] * 9)}]\n" for p, c in zip("abcdefgh", "bcdefghi",
                                                                  strict=True))
DEEP_BLOCK = "".join(f"{'  ' * i}k{i}:\n" for i in range(3000)) + "  " * 3000 + "v: 1\n"

CASES: list[Case] = [
    # scenario files
    ("not UTF-8", _run(b"name: x\n\xff\xfe\xfa\n"), "not UTF-8"),
    ("binary garbage", _run(bytes(range(256)) * 4), "not UTF-8"),
    ("nested 100,000 deep", _run("[" * 100_000), "nests deeper"),
    ("block-nested 3000 deep", _run(DEEP_BLOCK), "deeper"),
    ("empty file", _run(""), "is empty"),
    ("only comments", _run("# nothing here\n"), "is empty"),
    ("a list, not a mapping", _run("- a\n- b\n"), "must be a mapping"),
    ("invalid YAML", _run("object: [\n"), "not valid YAML"),
    ("unknown key", _run("base: paper\nobjekt: {}\n"), "unknown key"),
    ("wrong unit", _run("base: paper\nobject: {mass: 3 m}\n"), "object.mass"),
    ("out of range", _run("base: paper\nobject: {mass: -1 kg}\n"), "object.mass"),
    ("NaN start position", _run("base: paper\nrobot: {start_position: [.nan, 0, 0.3]}\n"),
     "start_position"),
    ("infinite wrist bias", _run("base: paper\nsensors: {wrist_wrench: {bias: [.inf, 0, 0]}}\n"),
     "bias"),
    ("NaN finger noise", _run("base: paper\nsensors: {finger_force: {noise: .nan}}\n"),
     "noise"),
    ("NaN motion phase", _run("base: paper\noperator: {motion: [{start: 1 s, duration: 2 s, "
                              "frequency: 1 Hz, amplitude: [1 mm, 1 mm], phase: [.nan, 0]}]}\n"),
     "phase"),
    ("name '..'", _run("base: paper\nname: ..\n"), "name"),
    ("name with a slash", _run("base: paper\nname: a/b\n"), "name"),
    ("base that does not exist", _run("base: no-such-base\n"), "no-such-base"),
    ("anchor bomb", _run(BOMB), "scenario"),
    ("zero duration", _run("base: paper\nduration: 0 s\n"), "duration"),
    ("a duration past a day", _run("base: paper\nduration: 1e9 s\n"), "less than or equal"),
    # --set values
    ("--set NaN", _set("duration=nan"), "duration"),
    ("--set unknown key", _set("nosuchkey=1"), "unknown key"),
    ("--set without '='", _set("duration"), "key.sub=value"),
    ("--set invalid YAML", _set("object.mass=["), "not valid YAML"),
    ("--set wrong unit", _set("object.mass=3 m"), "object.mass"),
    ("--set a day (refused, with its disk)", _set("duration=86400"), "GB of disk"),
    ("--set name=..", _set("name=.."), "name"),
    ("--set deep value", _set("object=" + "[" * 5000), "nests deeper"),
    # recordings
    ("bag metadata binary", _bag(bytes(range(256)) * 8), "metadata.yaml"),
    ("bag metadata invalid YAML", _bag("rosbag2_bagfile_information: [\n"), "metadata.yaml"),
    ("bag metadata not rosbag2", _bag("something: else\n"), "not a rosbag2"),
    ("bag embedding invalid YAML", _bag(json.dumps({"rosbag2_bagfile_information": {
        "custom_data": {"mmtele_scenario": "object: [\n"}}})), "not valid YAML"),
    ("journal header not JSON", _journal("{nope"), "damaged"),
    ("journal header, wrong columns", _journal(None), "does not match its header"),
    ("journal rows of random bytes", _journal(None, np.random.default_rng(3).bytes(112 * 8 * 50)),
     "does not match"),
    ("journal embedding invalid YAML", _journal(json.dumps(
        {"columns": ["t", "F1_meas"], "meta": {"mmtele_scenario": "a: ["}}),
        np.zeros(20, "<f8").tobytes()), "not valid YAML"),
    ("Parquet of a text column alone", _parquet(_strings), "lacks the columns"),
    ("Parquet whose finger force is lists", _parquet(_lists), "hold no numbers"),
    ("Parquet without t", _parquet(_no_t), "lacks the columns t"),
    ("--column onto no column of theirs", _with(_parquet(_lists), "--column", "w_meas=nope"),
     "as 'nope'"),
    ("--column of no column of ours", _with(_parquet(_lists), "--column", "force=F1"),
     "is not one of ours"),
    ("Parquet truncated", _parquet(None, b"PAR1" + bytes(100)), "damaged"),
    ("no such recording", lambda tmp: ["replay", str(tmp / "nowhere")], "neither a ROS 2"),
    # run folders
    ("--out holding a user's file", _with_user_file, "not an mmtele run"),
    ("--out that is a file", _onto_a_file, "is a file"),
    ("--out holding a previous run", _previous_run, "--force"),
    ("report of no folder", lambda tmp: ["report", str(tmp / "none")], "does not exist"),
    # command-line values
    ("teleop --rtt not a time", lambda tmp: ["teleop", "--rtt", "fast", "--out",
                                             str(tmp / "out")], "fast"),
    ("teleop --rtt negative", lambda tmp: ["teleop", "--rtt", "-5 ms", "--out",
                                           str(tmp / "out")], "--rtt"),
    ("robot --duration NaN", lambda tmp: ["robot", "--duration", "nan"], "--duration"),
    ("run --record unknown", lambda tmp: ["run", "--record", "some"], "--record"),
]


@pytest.mark.parametrize(("label", "make", "says"), CASES, ids=[c[0] for c in CASES])
def test_a_bad_input_gets_one_line_and_exit_2(label: str, make: Callable[[Path], list[str]],
                                              says: str, tmp_path: Path,
                                              capsys: pytest.CaptureFixture[str]) -> None:
    args = make(tmp_path)
    try:
        code = main(args)
    except SystemExit as exc:  # argparse's own refusal
        code = int(exc.code or 0)
    err = capsys.readouterr().err
    assert code == 2, (label, err)
    lines = [ln for ln in err.splitlines() if ln.strip() and not ln.startswith("usage:")
             and not ln.startswith(" ")]
    assert len(lines) == 1, (label, err)
    assert "Traceback" not in err and says in lines[0], (label, err)
    manifest = tmp_path / "out" / "manifest.json"
    if manifest.is_file():
        assert json.loads(manifest.read_text())["status"] != "complete" or label.startswith(
            "--out holding a previous run"), label


def _error_classes() -> dict[str, type]:
    """Every error class the package defines, by name, found in its source and imported."""
    import importlib
    import re

    import mmtele
    from mmtele.errors import MmteleError

    src = Path(mmtele.__file__).parent
    found: dict[str, type] = {}
    for f in sorted(src.rglob("*.py")):
        names = re.findall(r"^class (\w+Error)\(", f.read_text(encoding="utf-8"), flags=re.M)
        if not names:
            continue
        module = ".".join(("mmtele", *f.relative_to(src).with_suffix("").parts))
        mod = importlib.import_module(module)
        for name in names:
            cls = getattr(mod, name)
            assert issubclass(cls, MmteleError), f"{module}.{name} is no MmteleError"
            found[name] = cls
    return found


def test_every_error_the_package_defines_reaches_the_user_as_one_line(
        monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> None:
    import mmtele.cli

    classes = _error_classes()
    assert {"ScenarioError", "LogFileError", "BagError", "RunFolderError", "BackendError",
            "PacketError", "MissingExtraError", "KeyFileError"} <= set(classes)
    for name, cls in classes.items():
        def fail(_args: object, cls: type = cls, name: str = name) -> int:
            if name == "WireError":  # a frame's: the receiver's reason, then what it saw
                raise cls("a message", "over\n   two lines")
            raise cls("a message over\n   two lines")

        monkeypatch.setattr(mmtele.cli, "_cmd_scenarios", fail)
        code = main(["scenarios"])
        err = capsys.readouterr().err
        assert code == 2, (name, err)
        said = err.splitlines()
        assert said in (["mmtele: error: a message over two lines"],
                        ["mmtele: error: a message: over two lines"]), (name, err)
