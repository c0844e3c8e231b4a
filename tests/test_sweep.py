"""Sweeps on Dask: the spec validated before anything runs, the runs on a two-worker local
cluster equal to the same runs done one after another (to the bit, in every metric), a worker
killed mid-sweep costing only its run, and a second invocation running nothing new."""

from __future__ import annotations

import json
import os
import signal
import threading
import time
from pathlib import Path

import pytest

from mmtele.cli import main
from mmtele.sweeps.spec import SweepError, SweepSpec, expand, load_spec

SPEC = """
name: eight
base: paper
set: {duration: 1.5 s, analysis.inertial_windows: {}, analysis.flexible_windows: {}}
axes:
  object.mass: [250 g, 400 g]
  channel.forward.delay: {from: 0 ms, to: 20 ms, num: 2}
seeds: [0, 1]
"""


def _untimed(m: object) -> object:
    """Metrics without the wall clock's figures (how fast this machine ran the run)."""
    if isinstance(m, dict):
        return {k: _untimed(v) for k, v in m.items() if k not in ("wall_s", "real_time_factor")}
    return m


def _spec(tmp_path: Path, text: str, name: str = "s.yaml") -> Path:
    p = tmp_path / name
    p.write_text(text, encoding="utf-8")
    return p


def test_a_spec_expands_to_validated_runs_with_units(tmp_path: Path) -> None:
    spec = load_spec(_spec(tmp_path, SPEC))
    runs = expand(spec)
    assert len(runs) == 8 and len({r.key for r in runs}) == 8
    delays = sorted({r.scenario["channel"]["forward"]["delay"] for r in runs})
    assert delays == [0.0, pytest.approx(0.02)]
    assert {r.scenario["object"]["mass"] for r in runs} == {0.25, 0.4}
    assert [r.seed for r in runs[:2]] == [0, 1]
    # the key is the resolved scenario's: the same runs in another spec have the same keys
    again = expand(SweepSpec.model_validate({**spec.model_dump(), "name": "other"}))
    assert [r.key for r in again] == [r.key for r in runs]
    zipped = expand(SweepSpec.model_validate({
        "name": "z", "base": "paper", "set": {"duration": "1 s"},
        "zip": [{"channel.forward.delay": ["10 ms", "20 ms"],
                 "channel.backward.delay": {"from": "10 ms", "to": "20 ms", "num": 2}}]}))
    assert [(r.scenario["channel"]["forward"]["delay"],
             r.scenario["channel"]["backward"]["delay"]) for r in zipped] == \
        [(pytest.approx(0.01), pytest.approx(0.01)), (pytest.approx(0.02), pytest.approx(0.02))]


def test_cases_and_parts_expand_with_their_own_bases_tasks_and_seeds() -> None:
    spec = SweepSpec.model_validate({
        "name": "p", "base": "paper", "set": {"duration": "30 s"}, "seeds": [3],
        "parts": [
            {"name": "held", "cases": {"light": {"set": {"object.mass": "200 g"}},
                                       "squeezed": {"base": "paper-squeeze"}},
             "axes": {"channel.forward.delay": ["0 ms", "10 ms"]}},
            {"name": "delay", "task": "delay.case", "base": "teleop", "seeds": [1, 2],
             "set": {"duration": "2 s"}}]})
    runs = expand(spec)
    assert [(r.values.get("case"), r.values["part"], r.task, r.seed) for r in runs] == [
        ("light", "held", "metrics", 3), ("light", "held", "metrics", 3),
        ("squeezed", "held", "metrics", 3), ("squeezed", "held", "metrics", 3),
        (None, "delay", "delay.case", 1), (None, "delay", "delay.case", 2)]
    assert runs[0].scenario["object"]["mass"] == 0.2 and runs[2].scenario["object"]["mass"] \
        == pytest.approx(0.305)
    assert runs[2].scenario["operator"]["grip"] != runs[0].scenario["operator"]["grip"]
    assert runs[4].scenario["duration"] == 2.0 and runs[0].scenario["duration"] == 30.0
    # the same scenario under another task is another run
    other = expand(SweepSpec.model_validate({"name": "q", "base": "teleop", "task": "delay.case",
                                             "set": {"duration": "2 s"}, "seeds": [1]}))
    plain = expand(SweepSpec.model_validate({"name": "q", "base": "teleop",
                                             "set": {"duration": "2 s"}, "seeds": [1]}))
    assert other[0].key == runs[4].key != plain[0].key


@pytest.mark.parametrize(("text", "says"), [
    ("base: paper\naxes: {object.mas: [1, 2]}", "object.mas"),
    ("base: paper\naxes: {object.mass: {from: 1 s, to: 2 s, num: 3}}", "not a unit of mass"),
    ("base: paper\naxes: {object.mass: []}", "axis object.mass is empty"),
    ("base: paper\naxes: {object.mass: {from: 1 kg, to: 2 m, num: 3}}", "runs from a mass"),
    ("base: paper\nzip: [{object.mass: [1, 2], duration: [1 s]}]", "one length"),
    ("base: paper\naxes: {seed: [1, 2]}", "the spec sets itself"),
    ("base: paper\ntask: estimators.cases", "is not one of"),
    ("parts: [{name: a, axes: {object.mass: [1]}}]", "has no base"),
    ("base: paper\naxes: {object.mass: [1]}\nparts: [{name: a}]", "belong to each part"),
    ("base: paper\nparts: [{name: a}, {name: a}]", "one name"),
    ("base: paper\ncases: {x: {set: {object.mas: 1}}}", "object.mas"),
    ("base: paper\nseeds: 0", "seeds"),
    ("base: paper\naxis: {}", "axis"),
    ("base: paper\naxes: {object.mass: {from: 1 kg, to: 2 kg, num: 10000000}}",
     "less than or equal to 100000"),
    # refused from its lengths at once, not after validating ten million scenarios
    ("base: paper\naxes: {object.mass: {from: 1 kg, to: 2 kg, num: 100000}}\nseeds: 100",
     "10,000,000 runs is more than the 10,000"),
])
def test_a_bad_spec_is_one_line_and_exit_code_2(tmp_path: Path, text: str, says: str,
                                                capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SweepError, match=None):
        expand(load_spec(_spec(tmp_path, text)))
    assert main(["sweep", str(_spec(tmp_path, text)), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and says in err[0] and err[0].startswith("mmtele: error:"), err
    assert not (tmp_path / "o").exists()  # nothing ran, nothing was written


def test_dask_equals_sequential_survives_a_killed_worker_and_resumes(tmp_path: Path) -> None:
    pytest.importorskip("distributed")
    from dask.distributed import Client, LocalCluster

    from mmtele.sweeps.runner import run_sweep, sequential

    spec = load_spec(_spec(tmp_path, SPEC))
    sequential(spec, tmp_path / "seq")
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=None, host="127.0.0.1") as cluster, \
            Client(cluster) as client:
        killed: list[int] = []

        def kill_a_busy_worker() -> None:  # once the first run is done, mid-sweep
            deadline = time.time() + 300
            while time.time() < deadline and not list((tmp_path / "dask" / "done").glob(
                    "*.json")):
                time.sleep(0.05)
            pids = client.run(os.getpid)
            for addr, keys in client.processing().items():
                if keys and addr in pids:
                    os.kill(pids[addr], signal.SIGKILL)
                    killed.append(pids[addr])
                    return

        t = threading.Thread(target=kill_a_busy_worker)
        t.start()
        c = run_sweep(spec, tmp_path / "dask", client=client, progress=False)
        t.join()
        assert killed, "no worker was busy to kill"
        assert (c["completed"], c["failed"], c["skipped"]) == (8, 0, 0)
        # the same spec again: nothing new runs
        again = run_sweep(spec, tmp_path / "dask", client=client, progress=False)
        assert (again["completed"], again["skipped"]) == (0, 8)
        # a damaged record (a disk that filled mid-write): that run, and only it, runs again
        victim = next((tmp_path / "dask" / "done").glob("*.json"))
        good = victim.read_text()
        victim.write_text(good[: len(good) // 2])
        third = run_sweep(spec, tmp_path / "dask", client=client, progress=False)
        assert (third["completed"], third["skipped"]) == (1, 7)
    for f in (tmp_path / "seq" / "done").glob("*.json"):
        seq = _untimed(json.loads(f.read_text())["metrics"])
        par = _untimed(json.loads((tmp_path / "dask" / "done" / f.name).read_text())["metrics"])
        assert par == seq, f.name  # bit for bit, every metric but the wall clock's
    import pyarrow.parquet as pq

    table = pq.read_table(tmp_path / "dask" / "results.parquet").to_pydict()
    assert len(table["run"]) == 8 and set(table["status"]) == {"ok"}
    assert sorted(set(table["sweep.channel.forward.delay.si"])) == [0.0, pytest.approx(0.02)]
    assert (tmp_path / "dask" / "report.html").is_file()


def test_a_running_cluster_takes_the_sweep_by_its_address(tmp_path: Path) -> None:
    """``--scheduler``: ``dask scheduler`` and ``dask worker`` as a lab starts them, on loopback."""
    pytest.importorskip("distributed")
    import socket
    import subprocess
    import sys

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    addr = f"tcp://127.0.0.1:{port}"
    dask = str(Path(sys.executable).parent / "dask")
    procs = [subprocess.Popen([dask, "scheduler", "--host", "127.0.0.1", "--port", str(port),
                               "--no-dashboard"], stderr=subprocess.DEVNULL)]
    try:
        procs.append(subprocess.Popen([dask, "worker", addr, "--nworkers", "1", "--nthreads",
                                       "1", "--host", "127.0.0.1", "--no-dashboard"],
                                      stderr=subprocess.DEVNULL))
        spec = _spec(tmp_path, "base: paper\nset: {duration: 1 s, analysis.inertial_windows: {},"
                               " analysis.flexible_windows: {}}\naxes: {object.mass: [250 g, "
                               "400 g]}\n")
        assert main(["sweep", str(spec), "--scheduler", addr, "--out", str(tmp_path / "o"),
                     "--no-progress"]) == 0
        import pyarrow.parquet as pq

        table = pq.read_table(tmp_path / "o" / "results.parquet").to_pydict()
        assert table["status"] == ["ok", "ok"] and table["sweep.object.mass.si"] == [0.25, 0.4]
    finally:
        for p in reversed(procs):
            p.terminate()
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()


def test_a_large_sweep_runs_when_it_says_so(tmp_path: Path) -> None:
    from mmtele.sweeps.spec import count_runs

    text = "base: paper\naxes: {object.mass: {from: 1 kg, to: 2 kg, num: 101}}\nseeds: 100"
    assert count_runs(load_spec(_spec(tmp_path, text))) == 10_100
    small = "base: paper\nset: {duration: 1 s}\naxes: {object.mass: [1 kg, 2 kg]}\nseeds: 2\n"
    with pytest.raises(SweepError, match="--max-runs 4"):
        expand(load_spec(_spec(tmp_path, small + "max_runs: 3")))
    assert len(expand(load_spec(_spec(tmp_path, small + "max_runs: 4")))) == 4


def test_one_worker_per_host_warms_first_and_the_rest_load_after_it() -> None:
    # the first worker of each machine compiles (or loads) before any other starts, so the
    # rest load what it wrote instead of compiling the same functions side by side
    from mmtele.sweeps.runner import warm, warm_workers

    class Client:
        calls: list[list[str]] = []

        def scheduler_info(self) -> dict[str, dict[str, object]]:
            return {"workers": {a: {} for a in ("tcp://10.0.0.1:1", "tcp://10.0.0.1:2",
                                                "tcp://10.0.0.2:1", "tcp://10.0.0.2:2",
                                                "tcp://10.0.0.1:3")}}

        def run(self, f: object, workers: list[str]) -> dict[str, str]:
            assert f is warm
            self.calls.append(workers)
            return {w: "pid" for w in workers}

    c = Client()
    assert warm_workers(c) == 5
    assert c.calls == [["tcp://10.0.0.1:1", "tcp://10.0.0.2:1"],
                       ["tcp://10.0.0.1:2", "tcp://10.0.0.2:2", "tcp://10.0.0.1:3"]]
