"""A run folder belongs to one run: a user's files are never touched, ``--force`` replaces only
the previous run's own files, a full disk leaves a folder marked incomplete, and memory does not
grow with the run's length."""

from __future__ import annotations

import json
import os
import platform
import resource
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

from mmtele.cli import main

SHORT = str(Path(__file__).resolve().parent / "data" / "short.yaml")
EXE = [sys.executable, "-m", "mmtele.cli"]


def _manifest(folder: Path) -> dict:
    return json.loads((folder / "manifest.json").read_text())


def test_force_replaces_only_the_previous_runs_files(tmp_path: Path,
                                                      capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "r"
    assert main(["run", SHORT, "--out", str(out), "--no-progress"]) == 0
    first = _manifest(out)
    assert first["status"] == "complete" and first["seed"] == 1
    assert set(first["files"]) >= {"timeseries.parquet", "metrics.json", "report.html"}
    for name, size in first["files"].items():
        assert (out / name).stat().st_size == size, name
    (out / "notes.txt").write_text("the user's own")
    # without --force: refused, nothing changed
    assert main(["run", SHORT, "--out", str(out), "--no-progress", "--set", "seed=9"]) == 2
    assert "--force" in capsys.readouterr().err
    assert _manifest(out)["seed"] == 1
    # with it: the old run's files go (its report too), the user's file stays
    assert main(["run", SHORT, "--out", str(out), "--no-progress", "--no-report", "--force",
                 "--set", "seed=9"]) == 0
    second = _manifest(out)
    assert second["status"] == "complete" and second["seed"] == 9
    assert not (out / "report.html").exists() and not (out / "parameters.png").exists()
    assert (out / "notes.txt").read_text() == "the user's own"
    assert json.loads((out / "metrics.json").read_text())["seed"] == 9


def test_a_users_folder_and_bag_are_never_touched(tmp_path: Path,
                                                 capsys: pytest.CaptureFixture[str]) -> None:
    mine = tmp_path / "mine"
    (mine / "bag").mkdir(parents=True)
    (mine / "bag" / "keep.mcap").write_bytes(b"the user's recording")
    assert main(["run", SHORT, "--out", str(mine), "--no-progress", "--bag", "--force"]) == 2
    assert "not an mmtele run" in capsys.readouterr().err
    assert (mine / "bag" / "keep.mcap").read_bytes() == b"the user's recording"
    assert not (mine / "manifest.json").exists()


def test_record_summary_and_none_keep_the_metrics(tmp_path: Path) -> None:
    assert main(["run", SHORT, "--out", str(tmp_path / "s"), "--no-progress",
                 "--record", "summary"]) == 0
    assert (tmp_path / "s" / "report.html").is_file()
    assert not (tmp_path / "s" / "timeseries.parquet").exists()
    assert main(["run", SHORT, "--out", str(tmp_path / "n"), "--no-progress",
                 "--record", "none"]) == 0
    names = {p.name for p in (tmp_path / "n").iterdir()}
    assert names == {"manifest.json", "metrics.json", "scenario.yaml"}
    assert set(_manifest(tmp_path / "n")["files"]) == {"metrics.json", "scenario.yaml"}


def _limit_files_to_one_megabyte() -> None:
    resource.setrlimit(resource.RLIMIT_FSIZE, (1_000_000, 1_000_000))


def test_a_full_disk_is_one_line_and_an_incomplete_folder(tmp_path: Path) -> None:
    out = tmp_path / "full"
    r = subprocess.run([*EXE, "run", SHORT, "--out", str(out), "--no-progress"],
                       capture_output=True, text=True, timeout=300,
                       preexec_fn=_limit_files_to_one_megabyte)
    assert r.returncode == 2, r.stderr
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and "is full" in lines[0] and "Traceback" not in r.stderr
    assert _manifest(out)["status"] == "incomplete"


def _peaks(args: list[str]) -> Any:
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
    try:
        from memory import measure
    finally:
        sys.path.pop(0)
    peaks = measure([*EXE, *args])
    assert peaks.returncode == 0
    return peaks


def test_large_blocks_are_mapped_on_glibc() -> None:
    from mmtele.heap import fix_mmap_threshold

    assert fix_mmap_threshold() == (sys.platform == "linux"
                                    and platform.libc_ver()[0] == "glibc")


def test_memory_does_not_grow_with_the_runs_length(tmp_path: Path) -> None:
    # the whole process tree, sampled: the analysing parent and the simulating child together;
    # first a short run, so that nothing is still to compile (the compiler's memory is no run's)
    _peaks(["run", SHORT, "--out", str(tmp_path / "warm"), "--no-progress", "--record", "none"])
    # the short run holds every analysis window whole (the last ends at 140 s): a 75 s run cut
    # the slow windows to 15 s, and their longer loads in the 300 s run read as 10 % growth
    short = _peaks(["run", "paper", "--out", str(tmp_path / "a"), "--no-progress",
                    "--record", "none", "--set", "duration=150"])
    # four times as long, enough for what once grew with the run (the figures' overview lines,
    # the Parquet footer) to show; benchmarks/memory.py measures 150 s to 1200 s and 1 h
    long = _peaks(["run", "paper", "--out", str(tmp_path / "b"), "--no-progress",
                   "--record", "none", "--set", "duration=600"])
    print(f"150 s: {short}\n600 s: {long}")
    # private memory is what the run allocates; resident memory adds the shared libraries' pages
    # that the page cache happens to hold (326 to 399 MB for the same run), so it is printed and
    # held to the growth bound, and the absolute bound is on private memory
    assert short.private <= 400.0 and long.private <= 400.0, (short, long)
    assert long.private <= 1.1 * short.private, (short, long)
    assert long.tree <= 1.1 * short.tree, (short, long)


def test_arrow_allocates_from_the_c_library_unless_the_user_chose() -> None:
    # mimalloc, Arrow's default, kept what the analysis freed: 389 MB against 322 (heap.py)
    code = "import mmtele, pyarrow as pa; print(pa.default_memory_pool().backend_name)"
    env = {k: v for k, v in os.environ.items() if k != "ARROW_DEFAULT_MEMORY_POOL"}
    for chosen, want in ((None, "system"), ("mimalloc", "mimalloc")):
        e = env if chosen is None else {**env, "ARROW_DEFAULT_MEMORY_POOL": chosen}
        out = subprocess.run([sys.executable, "-c", code], env=e, capture_output=True,
                             text=True, check=True, timeout=120)
        assert out.stdout.strip() == want


def test_force_with_a_bag_refuses_before_it_deletes_anything(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "r"
    assert main(["run", SHORT, "--out", str(out), "--no-progress", "--no-report", "--bag",
                 "--set", "duration=2 s"]) == 0
    before = {p.relative_to(out): p.stat().st_size for p in out.rglob("*") if p.is_file()}
    (out / "bag" / "notes.txt").write_text("the user's own")
    capsys.readouterr()
    assert main(["run", SHORT, "--out", str(out), "--no-progress", "--force", "--bag",
                 "--set", "duration=2 s"]) == 2
    err = capsys.readouterr().err
    assert "notes.txt" in err and "nothing was deleted" in err and "Traceback" not in err
    after = {p.relative_to(out): p.stat().st_size for p in out.rglob("*") if p.is_file()}
    assert after == {**before, Path("bag/notes.txt"): len("the user's own")}
    assert _manifest(out)["status"] == "complete"


def _children_running(run_dir: Path) -> list[int]:
    found = []
    for proc in Path("/proc").iterdir():
        if not proc.name.isdigit():
            continue
        try:
            args = (proc / "cmdline").read_bytes().split(b"\0")
        except OSError:
            continue
        if b"mmtele.simprocess" in args and str(run_dir).encode() in args:
            found.append(int(proc.name))
    return found


@pytest.mark.skipif(not Path("/proc/self/cmdline").exists(), reason="reads /proc")
def test_a_killed_run_takes_its_simulation_child_with_it(tmp_path: Path) -> None:
    import os
    import signal
    import time

    out = tmp_path / "k"
    parent = subprocess.Popen([*EXE, "run", "paper", "--out", str(out), "--no-progress",
                               "--set", "duration=120 s"], stdout=subprocess.DEVNULL,
                              stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 120  # (the child loads the compiled loop first)
        while not (out / "timeseries.parquet").exists() or not _children_running(out):
            assert parent.poll() is None and time.monotonic() < deadline
            time.sleep(0.2)
        child = _children_running(out)
        parent.send_signal(signal.SIGKILL)
        parent.wait(timeout=10)
        deadline = time.monotonic() + 30
        while _children_running(out):  # bounded: the child sees its parent gone and stops
            assert time.monotonic() < deadline, f"simulation child {child} outlived its parent"
            time.sleep(0.1)
    finally:
        if parent.poll() is None:
            parent.kill()
        for pid in _children_running(out):
            os.kill(pid, signal.SIGKILL)
    assert _manifest(out)["status"] == "incomplete"
    from mmtele.analysis.timeseries import read_timeseries

    read_timeseries(out / "timeseries.parquet")  # what ran is readable (this raises if not)
