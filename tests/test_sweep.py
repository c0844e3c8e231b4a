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


@pytest.mark.parametrize(("text", "says"), [
    ("base: paper\naxes: {object.mas: [1, 2]}", "object.mas"),
    ("base: paper\naxes: {object.mass: {from: 1 s, to: 2 s, num: 3}}", "not a unit of mass"),
    ("base: paper\naxes: {object.mass: []}", "axis object.mass is empty"),
    ("base: paper\naxes: {object.mass: {from: 1 kg, to: 2 m, num: 3}}", "runs from a mass"),
    ("base: paper\nzip: [{object.mass: [1, 2], seed: [1]}]", "one length"),
    ("base: paper\nseeds: 0", "seeds"),
    ("base: paper\naxis: {}", "axis"),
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
