"""End to end: the CLI runs a short scenario into a temp folder, and regenerates its report."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from mmtele.analysis.timeseries import read_timeseries
from mmtele.cli import main
from mmtele.errors import LogFileError


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    short = Path(__file__).resolve().parent / "data" / "short.yaml"
    out = tmp_path_factory.mktemp("run") / "short"
    assert main(["run", str(short), "--out", str(out), "--no-progress"]) == 0
    return out


def test_run_writes_a_complete_folder(run_dir: Path, capsys: pytest.CaptureFixture[str]) -> None:
    for name in ("timeseries.parquet", "scenario.yaml", "metrics.json", "report.html",
                 "inertial_force_x.png", "flexible_force.png", "parameters.png", "spectra.png",
                 "rendered.png"):
        assert (run_dir / name).is_file(), name
    metrics = json.loads((run_dir / "metrics.json").read_text())
    assert metrics["scenario"] == "short"
    assert metrics["counters"]["flexible_skipped"] == 0
    assert 0.0 < metrics["headline"]["inertial_error_fast_pct"] < 10.0
    table = pq.read_table(run_dir / "timeseries.parquet")
    assert table.num_rows == 12_000
    assert table.schema.field("F1_true").metadata[b"unit"] == b"N"
    html = (run_dir / "report.html").read_text()
    assert "2.10 %" in html and "20.41 %" in html and "10.56 s" in html
    assert 'src="inertial_force_x.png"' in html


def test_run_is_reproducible(run_dir: Path, tmp_path: Path) -> None:
    again = tmp_path / "again"
    assert main(["run", str(run_dir / "scenario.yaml"), "--out", str(again), "--no-progress",
                 "--no-report"]) == 0
    a, _ = read_timeseries(run_dir / "timeseries.parquet")
    b, _ = read_timeseries(again / "timeseries.parquet")
    np.testing.assert_array_equal(a, b)


def test_report_regenerates(run_dir: Path, capsys: pytest.CaptureFixture[str]) -> None:
    (run_dir / "parameters.png").unlink()
    assert main(["report", str(run_dir)]) == 0
    assert (run_dir / "parameters.png").is_file()
    assert "inertial (x), fast band" in capsys.readouterr().out


def test_user_errors_exit_2_with_one_line(tmp_path: Path,
                                          capsys: pytest.CaptureFixture[str]) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: bad\nobject: {mass: 3 m}\n")
    assert main(["run", str(bad), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("mmtele: error:") and "object.mass" in err and "Traceback" not in err
    assert main(["report", str(tmp_path / "nothing")]) == 2
    assert "does not exist" in capsys.readouterr().err
    assert main(["run", "no-such-scenario"]) == 2


def test_damaged_recording_is_reported(run_dir: Path, tmp_path: Path,
                                       capsys: pytest.CaptureFixture[str]) -> None:
    broken = tmp_path / "broken"
    broken.mkdir()
    (broken / "scenario.yaml").write_bytes((run_dir / "scenario.yaml").read_bytes())
    data = (run_dir / "timeseries.parquet").read_bytes()
    (broken / "timeseries.parquet").write_bytes(data[: len(data) // 2])
    with pytest.raises(LogFileError, match="damaged"):
        read_timeseries(broken / "timeseries.parquet")
    assert main(["report", str(broken)]) == 2
    assert "damaged" in capsys.readouterr().err


def test_scenarios_lists_the_shipped_ones(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["scenarios"]) == 0
    out = capsys.readouterr().out
    assert "paper " in out and "paper-squeeze" in out and "paper-rigid" in out


def test_interrupted_run_leaves_a_readable_recording(tmp_path: Path) -> None:
    from mmtele.runs import execute, regenerate
    from mmtele.scenario import load_scenario

    sc = load_scenario("paper")
    calls = []

    def stop_after_first_chunk(ticks: int) -> None:
        calls.append(ticks)
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        execute(sc, tmp_path / "cut", progress=stop_after_first_chunk)
    record, _ = read_timeseries(tmp_path / "cut" / "timeseries.parquet")
    metrics = json.loads((tmp_path / "cut" / "metrics.json").read_text())
    ran = metrics["incomplete"]["ticks"]
    assert calls[0] <= ran < sc.n_ticks and metrics["incomplete"]["of"] == sc.n_ticks
    assert record.shape[0] == ran and np.all(np.isfinite(record[:, 0]))
    manifest = json.loads((tmp_path / "cut" / "manifest.json").read_text())
    assert manifest["status"] == "incomplete"
    metrics, report = regenerate(tmp_path / "cut")
    assert report.is_file() and metrics["incomplete"]["ticks"] == ran


@pytest.mark.parametrize("duration", ["nan", "-5", "1e9", "inf", "ten"])
def test_a_side_refuses_a_duration_it_cannot_run(duration: str) -> None:
    import subprocess
    import sys

    r = subprocess.run([sys.executable, "-m", "mmtele.cli", "robot", "--duration", duration],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and "--duration" in r.stderr and "Traceback" not in r.stderr


@pytest.mark.parametrize("argv, extra", [
    (["teleop", "--duration", "5"], "live"),
    (["robot", "--duration", "5"], "live"),
    (["robot", "--duration", "5"], "live"),
    (["operator", "--duration", "5"], "live"),
    (["relay", "--duration", "5"], "live"),
    (["run", "paper", "--bag"], "bag"),
    (["run", "paper-squeeze", "--set", "robot.backend=mujoco"], "mujoco"),
    (["study", "estimators", "--mujoco", "--quick"], "mujoco"),
    (["run", "mujoco-short"], "mujoco"),
])
def test_a_missing_extra_is_named_before_the_command_starts(
        argv: list[str], extra: str, monkeypatch: pytest.MonkeyPatch,
        capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    import mmtele.extras

    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(mmtele.extras, "installed", lambda name: name != extra)
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and f"the {extra} extra" in err[0] and f"mmtele[{extra}]" in err[0]
    assert not any(tmp_path.iterdir())  # nothing started, nothing written


def test_the_teleop_verdict_says_only_what_the_fade_did() -> None:
    from mmtele.analysis.live import verdict as _teleop_verdict

    def sides(fade: list[int | None]) -> dict:
        clock = {"missed_deadlines": 0, "ticks": 1000}
        return {"sides": {"robot": {"clock": clock}, "operator": {"clock": clock, "link_loss": {
            "losses_detected": len(fade), "fade_after_detection_ticks": fade}}}}

    back = _teleop_verdict(sides([None]))
    assert "1 came back before the fade reached zero" in back and "not completed" in back
    assert "faded to zero" not in back
    both = _teleop_verdict(sides([None, 80]))
    assert "1 faded to zero (detection to zero force at most 80 ticks)" in both
    assert both.endswith("fade tested")
    idle = _teleop_verdict(sides([0]))
    assert "1 while the force was still zero" in idle and "fade tested" not in idle
    assert "link healthy" in _teleop_verdict(sides([])) and "not tested" in \
        _teleop_verdict(sides([]))


def test_a_report_of_an_incomplete_folder_says_so_and_exits_non_zero(
        run_dir: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    import shutil

    cut = tmp_path / "cut"
    shutil.copytree(run_dir, cut)
    manifest = json.loads((cut / "manifest.json").read_text())
    manifest["status"] = "incomplete"  # as a run killed after its simulation leaves it
    (cut / "manifest.json").write_text(json.dumps(manifest))
    assert main(["report", str(cut)]) == 1
    assert "is incomplete" in capsys.readouterr().err
    html = (cut / "report.html").read_text()
    assert "Incomplete run" in html and html.index("Incomplete run") < html.index("<h2>")
    assert main(["report", str(cut), "--incomplete-ok"]) == 0


def test_every_option_of_every_command_says_what_it_does() -> None:
    import argparse

    from mmtele.cli import build_parser

    sub = next(a for a in build_parser()._actions
               if isinstance(a, argparse._SubParsersAction))
    silent = [(name, a.dest) for name, sp in sub.choices.items() for a in sp._actions
              if not a.help and not isinstance(a, argparse._HelpAction)]
    assert silent == []


def test_replays_of_two_runs_bags_do_not_meet_in_one_folder(tmp_path: Path) -> None:
    from mmtele.runs import default_replay_folder

    a, b = tmp_path / "run-a" / "bag", tmp_path / "run-b" / "bag"
    assert default_replay_folder(a) == Path("runs/replay-run-a-bag")
    assert default_replay_folder(b) != default_replay_folder(a)
    assert default_replay_folder(tmp_path / "x" / "timeseries.parquet") == Path(
        "runs/replay-x-timeseries")
    assert default_replay_folder(tmp_path / "lab-2026.mcap") == Path("runs/replay-lab-2026.mcap")


def test_the_old_side_commands_are_aliases_of_the_new() -> None:
    from mmtele.cli import build_parser

    for old, new in (("slave", "robot"), ("master", "operator")):
        assert build_parser().parse_args([old]).side == new == build_parser().parse_args(
            [new]).side
