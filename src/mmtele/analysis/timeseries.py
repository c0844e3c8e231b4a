"""A run's files: the time series in Parquet, the resolved scenario, the metrics.

Every file is written to a temporary name in the same folder and renamed into place, so a run
interrupted while writing leaves the previous file or none, never a truncated one. Reading a
missing or damaged file raises :class:`~mmtele.errors.LogFileError` naming the file.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import yaml
from numpy.typing import NDArray

from mmtele.errors import LogFileError, ScenarioError
from mmtele.scenario import Scenario, scenario_from_dict
from mmtele.simulation.record import UNITS

TIMESERIES = "timeseries.parquet"
SCENARIO = "scenario.yaml"
METRICS = "metrics.json"


def _atomic_write(path: Path, write: Any) -> None:
    tmp = path.with_name(f".{path.name}.tmp")
    write(tmp)
    os.replace(tmp, path)


def write_timeseries(path: Path, record: NDArray[np.float64], columns: tuple[str, ...]) -> None:
    """Write the record (N, n_columns) as Parquet with each column's unit in its metadata."""
    fields = [pa.field(name, pa.float64(), metadata={"unit": UNITS.get(name, "")})
              for name in columns]
    table = pa.Table.from_arrays([pa.array(record[:, i]) for i in range(len(columns))],
                                 schema=pa.schema(fields, metadata={"producer": "mmtele"}))
    _atomic_write(path, lambda p: pq.write_table(table, p, compression="zstd"))


def read_timeseries(path: Path) -> tuple[NDArray[np.float64], tuple[str, ...]]:
    """Read a Parquet time series back into ``(record, columns)``."""
    if not path.is_file():
        raise LogFileError(f"time series {str(path)!r} does not exist")
    try:
        table = pq.read_table(path)
    except (pa.ArrowException, OSError) as exc:
        raise LogFileError(f"time series {str(path)!r} is damaged: {exc}") from None
    columns = tuple(table.column_names)
    if "t" not in columns:
        raise LogFileError(f"time series {str(path)!r} has no 't' column")
    record = np.column_stack([table.column(c).to_numpy(zero_copy_only=False).astype(float)
                              for c in columns])
    return record, columns


class Journal:
    """A record written as it is made, so a process killed mid-run leaves a readable file:
    ``<path>`` holds the rows as raw little-endian float64, appended (and flushed) block by
    block; ``<path>.json`` names the columns. :func:`read_journal` reads it back, dropping a last
    row the kill cut short. The live sides keep one beside the Parquet they write on exit."""

    def __init__(self, path: Path, columns: tuple[str, ...],
                 meta: dict[str, Any] | None = None) -> None:
        self.path = Path(path)
        self.ncols = len(columns)
        header = {"format": "float64-le rows", "columns": list(columns), "meta": meta or {}}
        _atomic_write(self.path.with_name(self.path.name + ".json"),
                      lambda p: p.write_text(json.dumps(header) + "\n", encoding="utf-8"))
        self.fh = self.path.open("wb")
        self.written = 0

    def append(self, rows: NDArray[np.float64]) -> None:
        if rows.shape[0]:
            self.fh.write(np.ascontiguousarray(rows, dtype="<f8").tobytes())
            self.fh.flush()
            self.written += rows.shape[0]

    def close(self) -> None:
        self.fh.close()


def journal_meta(path: Path) -> dict[str, Any]:
    """What a :class:`Journal`'s writer said of it (e.g. the scenario)."""
    head = Path(path).with_name(Path(path).name + ".json")
    info = _read_mapping(head, "journal header", json.loads, json.JSONDecodeError)
    meta = info.get("meta")
    return dict(meta) if isinstance(meta, dict) else {}


def read_journal(path: Path) -> tuple[NDArray[np.float64], tuple[str, ...]]:
    """A :class:`Journal` back as ``(record, columns)``."""
    head = Path(path).with_name(Path(path).name + ".json")
    info = _read_mapping(head, "journal header", json.loads, json.JSONDecodeError)
    columns = tuple(info.get("columns") or ())
    if not columns or "t" not in columns:
        raise LogFileError(f"journal header {str(head)!r} names no columns")
    if not Path(path).is_file():
        raise LogFileError(f"journal {str(path)!r} does not exist")
    raw = np.fromfile(path, dtype="<f8")
    rows = raw.shape[0] // len(columns)
    return raw[: rows * len(columns)].reshape(rows, len(columns)).astype(float), columns


def write_scenario(path: Path, sc: Scenario) -> None:
    """Write the resolved scenario (every default filled in) as YAML, in SI units."""
    text = yaml.safe_dump(sc.model_dump(mode="json"), sort_keys=False)
    _atomic_write(path, lambda p: p.write_text(text, encoding="utf-8"))


def _read_mapping(path: Path, label: str, parse: Any, errors: Any) -> dict[str, Any]:
    """Read a file that must hold one mapping, naming it ``label`` in every error."""
    if not path.is_file():
        raise LogFileError(f"{label} {str(path)!r} does not exist")
    try:
        data = parse(path.read_text(encoding="utf-8"))
    except (errors, OSError) as exc:
        raise LogFileError(f"{label} {str(path)!r} is damaged: {exc}") from None
    if not isinstance(data, dict):
        raise LogFileError(f"{label} {str(path)!r} is damaged: not a mapping")
    return data


def read_scenario(path: Path) -> Scenario:
    """Read a run's resolved scenario."""
    data = _read_mapping(path, "scenario", yaml.safe_load, yaml.YAMLError)
    try:
        return scenario_from_dict(data, source=repr(str(path)))
    except ScenarioError as exc:
        raise LogFileError(str(exc)) from None


def _jsonable(obj: Any) -> Any:
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.generic):
        obj = obj.item()
    if isinstance(obj, float) and not np.isfinite(obj):
        return None  # JSON has no NaN or infinity; null reads as "not defined"
    return obj


def write_metrics(path: Path, metrics: dict[str, Any]) -> None:
    """Write metrics as JSON (NaN and infinity as null)."""
    text = json.dumps(_jsonable(metrics), indent=2, allow_nan=False)
    _atomic_write(path, lambda p: p.write_text(text + "\n", encoding="utf-8"))


def read_metrics(path: Path) -> dict[str, Any]:
    """Read a run's metrics."""
    return _read_mapping(path, "metrics", json.loads, json.JSONDecodeError)
