"""mmtele.api: a run, its series and DataFrame, a replay, an old folder, and its one-line errors;
and examples/api_tour.py as a user runs it."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from mmtele import api
from mmtele.errors import LogFileError, MissingExtraError, ScenarioError

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "api_tour.py"


@pytest.fixture(scope="module")
def short_run(tmp_path_factory: pytest.TempPathFactory) -> api.Run:
    out = tmp_path_factory.mktemp("api") / "run"
    with pytest.warns(UserWarning, match="shorter than"):
        return api.run("paper", {"duration": 3}, out=out, report=False)


def test_a_run_is_its_folder(short_run: api.Run) -> None:
    assert short_run.kind == "run" and short_run.status == "complete"
    assert short_run.scenario.duration == 3
    on_disk = json.loads((short_run.path / "metrics.json").read_text())
    assert short_run.metrics == on_disk
    assert short_run.report is None  # report=False


def test_series_is_a_structured_array_of_the_asked_window(short_run: api.Run) -> None:
    ts = short_run.series(["K_hat", "F1_meas"], start=1.0, end=2.0)
    assert ts.dtype.names == ("t", "K_hat", "F1_meas")
    assert ts.size == 1000  # 1 kHz
    assert ts["t"][0] >= 1.0 and ts["t"][-1] < 2.0
    whole = short_run.series(["F1_meas"])
    assert whole.size == short_run.scenario.n_ticks
    i = int(np.searchsorted(whole["t"], 1.0))
    assert np.array_equal(whole["F1_meas"][i:i + 1000], ts["F1_meas"], equal_nan=True)
    assert short_run.units["F1_meas"] == "N" and short_run.units["t"] == "s"


def test_dataframe_is_the_series_indexed_by_time(short_run: api.Run) -> None:
    pytest.importorskip("pandas")
    df = short_run.dataframe(["F1_meas"], start=2.0)
    ts = short_run.series(["F1_meas"], start=2.0)
    assert df.index.name == "t" and list(df.columns) == ["F1_meas"]
    assert np.array_equal(df["F1_meas"].to_numpy(), ts["F1_meas"], equal_nan=True)
    assert df.attrs["units"]["F1_meas"] == "N"


def test_dataframe_without_pandas_names_the_extra(short_run: api.Run,
                                                 monkeypatch: pytest.MonkeyPatch) -> None:
    import mmtele.extras

    real = mmtele.extras.installed
    monkeypatch.setattr(mmtele.extras, "installed", lambda e: e != "pandas" and real(e))
    with pytest.raises(MissingExtraError, match=r"pip install 'mmtele\[pandas\]'"):
        short_run.dataframe()


def test_replay_of_a_run_gives_its_estimates(short_run: api.Run, tmp_path: Path) -> None:
    again = api.replay(short_run.path, out=tmp_path / "replay", report=False)
    assert again.kind == "replay" and again.status == "complete"
    k_run, k_replay = (r.metrics["flexible"]["K_final"] for r in (short_run, again))
    assert math.isfinite(k_replay) and k_replay > 0
    assert api.open_run(again.path).metrics == again.metrics
    assert k_run > 0


@pytest.mark.parametrize("call, error, match", [
    (lambda r: r.series(["no_such_column"]), LogFileError, "no column no_such_column"),
    (lambda r: r.series(start=50.0), LogFileError, "no tick"),
    (lambda r: r.series(start=2.0, end=1.0), LogFileError, "is not before"),
    (lambda r: api.open_run(r.path / "nowhere"), LogFileError, "does not exist"),
    (lambda r: api.run("paper", "duration=3"), ScenarioError, "not one string"),
    (lambda r: api.run("paper", {"no_such_key": 1}), ScenarioError, "no_such_key"),
])
def test_bad_input_is_one_clear_error(short_run: api.Run, call, error, match) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(error, match=match):
        call(short_run)


def test_the_example_runs(tmp_path: Path) -> None:
    out = subprocess.run([sys.executable, str(EXAMPLE), "--duration", "4", "--out",
                          str(tmp_path)], capture_output=True, text=True, timeout=300,
                         check=False)
    assert out.returncode == 0, out.stderr
    assert "final estimates: K " in out.stdout
    assert "ticks from 3.000 s" in out.stdout
    assert "replayed: K " in out.stdout
