"""A run's files: the time series in Parquet, the resolved scenario, the metrics.

Every file is written to a temporary name in the same folder and renamed into place, so a run
interrupted while writing leaves the previous file or none, never a truncated one. Reading a
missing or damaged file raises :class:`~mmtele.errors.LogFileError` naming the file.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import yaml
from numpy.typing import NDArray

if TYPE_CHECKING:
    import pyarrow as pa

from mmtele.errors import LogFileError, ScenarioError
from mmtele.record import UNITS
from mmtele.scenario import Scenario, scenario_from_dict

TIMESERIES = "timeseries.parquet"
SCENARIO = "scenario.yaml"
METRICS = "metrics.json"


def _atomic_write(path: Path, write: Any) -> None:
    tmp = path.with_name(f".{path.name}.tmp")
    write(tmp)
    os.replace(tmp, path)


FLOAT64_COLUMNS = frozenset(
    ["t"] + [c for c in UNITS if c.endswith("_meas") or c.startswith("seq_")])
"""The columns a run folder keeps in float64; every other is float32. ``t``: float32 resolves
7.8 ms at a day (1e5 s); the measured inputs (``*_meas``): a replay of the run folder feeds the
estimators what the run fed them, to the bit; the sequence numbers: float32 counts exactly only
to 2**24 (4.7 h at 1 kHz). Everything else is an estimate, a truth or a force, where float32's
relative resolution of 6e-8 is far below any sensor's noise."""

ROW_GROUP = 30000
"""Rows per Parquet row group (30 s at 1 kHz, 15 MB in memory): what a writer holds before it
writes, and what a reader reads at a time. Fewer, larger groups keep the footer small: with
10 000 rows the private memory of a 1200 s run was 1.11 times a 150 s run's, with 30 000 it is
1.03 times (``benchmarks/memory.py``)."""
ZSTD_LEVEL = 6
"""zstd's level for a time series: paper's 150 s is 21.3 MB at 6, 22.1 MB at pyarrow's default,
20.6 MB at 15, which takes 9 times as long to write (1.5 s)."""

MAX_RECORD_TICKS = 3_600_000
"""The most rows one time series holds (1 h at 1 kHz). A Parquet writer keeps what it knows of
every row group until it writes the footer, and a reader holds the footer: together about
0.2 MB per row group of our 124 columns, beside what the run needs anyway. A day's 2880 row
groups would need some 600 MB more, so a longer run is refused before it starts
(:func:`mmtele.runs.check_recordable`)."""


def _schema(columns: tuple[str, ...]) -> pa.Schema:
    import pyarrow as pa

    fields = [pa.field(name, pa.float64() if name in FLOAT64_COLUMNS or name not in UNITS
                       else pa.float32(), metadata={"unit": UNITS.get(name, "")})
              for name in columns]
    return pa.schema(fields, metadata={"producer": "mmtele"})


def same_columns(a: Path, b: Path, names: list[str]) -> list[str]:
    """The columns ``names`` that the time series ``a`` and ``b`` hold bit for bit alike, as
    stored, compared a row group and a column at a time; none if their row groups differ
    (both written by :class:`TimeseriesWriter` over the same rows, they do not)."""
    import pyarrow.parquet as pq

    fa, fb = pq.ParquetFile(a), pq.ParquetFile(b)
    groups = fa.metadata.num_row_groups
    if groups != fb.metadata.num_row_groups or any(
            fa.metadata.row_group(g).num_rows != fb.metadata.row_group(g).num_rows
            for g in range(groups)):
        return []

    def alike(name: str) -> bool:
        for g in range(groups):
            x = fa.read_row_group(g, columns=[name]).column(0).to_numpy()
            y = fb.read_row_group(g, columns=[name]).column(0).to_numpy()
            if x.dtype != y.dtype or not np.array_equal(x.view(np.uint8), y.view(np.uint8)):
                return False
        return True

    return [n for n in names if alike(n)]


def rewrite_without(path: Path, drop: list[str]) -> None:
    """Write the time series at ``path`` again without the columns ``drop``, a row group at a
    time, as :class:`TimeseriesWriter` writes (the same encodings, units and producer)."""
    import pyarrow.parquet as pq

    f = pq.ParquetFile(path)
    schema = f.schema_arrow
    for name in drop:
        schema = schema.remove(schema.get_field_index(name))
    tmp = path.with_name(f".{path.name}.tmp")
    try:
        with pq.ParquetWriter(tmp, schema, compression="zstd", compression_level=ZSTD_LEVEL,
                              use_dictionary=False, use_byte_stream_split=True) as w:
            for g in range(f.metadata.num_row_groups):
                w.write_table(f.read_row_group(g, columns=schema.names))
        os.replace(tmp, path)
    except OSError as exc:
        tmp.unlink(missing_ok=True)
        raise LogFileError(f"cannot write {str(path)!r}: {exc}") from None


class TimeseriesWriter:
    """A Parquet time series written as the run goes, a row group at a time, so that memory
    holds one row group whatever the run's length. zstd compression over byte-stream-split
    floats (the encoding that lets a compressor see a float's exponent bytes together: 8.7 MB
    per simulated minute against 21 MB for plain float64). Written to a hidden name and renamed
    into place by :meth:`close`, so a folder never holds a truncated file under the real name;
    :meth:`abort` keeps what was written, closed and readable, under the real name."""

    def __init__(self, path: Path, columns: tuple[str, ...]) -> None:
        import pyarrow.parquet as pq

        self.path = Path(path)
        self.columns = tuple(columns)
        self.schema = _schema(self.columns)
        self.tmp = self.path.with_name(f".{self.path.name}.tmp")
        # one row group, column by column in its file type, filled in place
        self.buf = [np.empty(ROW_GROUP, dtype=f.type.to_pandas_dtype()) for f in self.schema]
        self._held = 0
        self.rows = 0
        try:
            self.writer = pq.ParquetWriter(self.tmp, self.schema, compression="zstd",
                                           compression_level=ZSTD_LEVEL, use_dictionary=False,
                                           use_byte_stream_split=True)
        except OSError as exc:
            raise LogFileError(f"cannot write {str(self.path)!r}: {exc}") from None

    def append(self, rows: NDArray[np.float64]) -> None:
        """Add rows (n, len(columns)); a row group goes to disk whenever one is full."""
        a = 0
        while a < rows.shape[0]:
            n = min(rows.shape[0] - a, ROW_GROUP - self._held)
            with np.errstate(over="ignore"):  # beyond float32's 3.4e38: stored as +-inf
                for i, b in enumerate(self.buf):
                    b[self._held:self._held + n] = rows[a:a + n, i]
            self._held += n
            a += n
            if self._held == ROW_GROUP:
                self._flush()

    def _flush(self) -> None:
        import pyarrow as pa

        arrays = [pa.array(b[:self._held]) for b in self.buf]
        try:
            self.writer.write_table(pa.Table.from_arrays(arrays, schema=self.schema))
        except OSError as exc:
            raise LogFileError(f"cannot write {str(self.path)!r}: {exc}") from None
        self.rows += self._held
        self._held = 0

    def close(self) -> None:
        """Write what is held and put the file in place."""
        if self._held:
            self._flush()
        try:
            self.writer.close()
            os.replace(self.tmp, self.path)
        except OSError as exc:
            raise LogFileError(f"cannot write {str(self.path)!r}: {exc}") from None

    def abort(self) -> None:
        """Keep what was written (an interrupted run's shorter record), or nothing."""
        try:
            if self._held:
                self._flush()
            self.writer.close()
            os.replace(self.tmp, self.path)
        except Exception:  # noqa: BLE001 - a full disk, a closed file: keep what is readable
            try:
                self.writer.close()
                os.replace(self.tmp, self.path)
            except Exception:  # noqa: BLE001 - nothing readable: nothing under the real name
                self.tmp.unlink(missing_ok=True)


def write_timeseries(path: Path, record: NDArray[np.float64], columns: tuple[str, ...]) -> None:
    """Write a record (N, n_columns) as a Parquet time series with each column's unit in its
    metadata (:class:`TimeseriesWriter`, all at once)."""
    w = TimeseriesWriter(path, columns)
    for i in range(0, max(record.shape[0], 1), ROW_GROUP):
        w.append(record[i:i + ROW_GROUP])
    w.close()


def read_timeseries(path: Path) -> tuple[NDArray[np.float64], tuple[str, ...]]:
    """Read a whole Parquet time series back into ``(record, columns)`` (float64). For a run of
    any length read it a row group at a time instead (:class:`mmtele.analysis.source.
    ParquetSource`)."""
    from mmtele.analysis.source import ParquetSource

    src = ParquetSource(path)
    return src.load(src.columns), src.columns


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


def read_journal(path: Path) -> tuple[NDArray[np.float64], tuple[str, ...]]:
    """A :class:`Journal` back as ``(record, columns)``, whole (a long one a block at a time:
    :class:`~mmtele.analysis.source.JournalSource`)."""
    from mmtele.analysis.source import JournalSource

    src = JournalSource(path)
    return src.load(src.columns), src.columns


def journal_to_parquet(journal: Path, parquet: Path) -> int:
    """Write a journal's rows as a Parquet time series, a row group at a time; returns the
    rows written."""
    from mmtele.analysis.source import JournalSource

    src = JournalSource(journal)
    w = TimeseriesWriter(parquet, src.columns)
    try:
        for blk in src.blocks(src.columns):
            w.append(blk)
    except BaseException:
        w.abort()
        raise
    w.close()
    return src.n_rows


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
    except (errors, OSError, UnicodeDecodeError, RecursionError) as exc:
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
