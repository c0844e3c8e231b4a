"""Where the analysis reads a run's record from: an array in memory or a Parquet file on disk.

The analysis never holds a whole long run: it reads the columns it needs a block at a time
(:meth:`RecordSource.blocks`), or one analysis window's rows (:meth:`RecordSource.load`). A
Parquet source reads row group by row group, so memory holds one row group (10 s at 1 kHz) of the
columns asked for, whatever the run's length. Rows are ticks; ``t`` [s] rises along them.

A file that is not a time series (a column of strings or lists, no ``t``) raises
:class:`~mmtele.errors.LogFileError` naming the column before anything is read.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
from numpy.typing import NDArray

from mmtele.errors import LogFileError
from mmtele.record import RENAMED

BLOCK = 10_000
"""Rows an in-memory source hands out at a time (a Parquet source: one row group)."""


def _float64(col: pa.ChunkedArray) -> NDArray[np.float64]:
    """A numeric Arrow column as float64, nulls as NaN, read from its buffers: Arrow's own
    ``to_numpy`` imports pandas (46 MB) on first use."""
    import pyarrow.compute as pc

    out = np.empty(len(col))
    at = 0
    for arr in col.chunks:
        if not pa.types.is_floating(arr.type):
            arr = pc.cast(arr, pa.float64())
        if arr.null_count:
            arr = pc.fill_null(arr, float("nan"))
        dtype = np.float32 if pa.types.is_float32(arr.type) else np.float64
        if pa.types.is_float16(arr.type):
            arr, dtype = pc.cast(arr, pa.float64()), np.float64
        data = np.frombuffer(arr.buffers()[1], dtype=dtype, count=len(arr), offset=arr.offset)
        out[at:at + len(arr)] = data
        at += len(arr)
    return out


class RecordSource(ABC):
    """A run's record, read by column and by block. ``columns`` names every column,
    ``n_rows`` counts the rows."""

    columns: tuple[str, ...]
    n_rows: int

    @abstractmethod
    def blocks(self, names: list[str] | tuple[str, ...], start: int = 0,
               stop: int | None = None) -> Iterator[NDArray[np.float64]]:
        """Consecutive blocks (rows, len(names)) of rows ``start`` to ``stop``, in order."""

    def load(self, names: list[str] | tuple[str, ...], start: int = 0,
             stop: int | None = None) -> NDArray[np.float64]:
        """Rows ``start`` to ``stop`` of the columns ``names``, in one array (rows, len)."""
        parts = list(self.blocks(names, start, stop))
        if not parts:
            return np.empty((0, len(names)))
        return parts[0] if len(parts) == 1 else np.concatenate(parts)

    def rows_between(self, a: float, b: float) -> tuple[int, int]:
        """The rows with ``a <= t < b``: ``(first, end)`` (``t`` rises along the rows)."""
        first = end = None
        row = 0
        for blk in self.blocks(["t"]):
            t = blk[:, 0]
            if first is None and t.size and t[-1] >= a:
                first = row + int(np.searchsorted(t, a, side="left"))
            if t.size and t[-1] >= b:
                end = row + int(np.searchsorted(t, b, side="left"))
                break
            row += t.size
        first = self.n_rows if first is None else first
        end = self.n_rows if end is None else end
        return first, max(first, end)

    def last(self, names: list[str] | tuple[str, ...]) -> NDArray[np.float64]:
        """The last row of the columns ``names`` (NaN for an empty record)."""
        if self.n_rows == 0:
            return np.full(len(names), np.nan)
        return self.load(names, self.n_rows - 1)[-1]

    def index(self, name: str) -> int:
        try:
            return self.columns.index(name)
        except ValueError:
            raise LogFileError(f"the record has no column {name!r}") from None


class ArraySource(RecordSource):
    """A record held in memory (N, n_columns): a short run, a study's run, a test's."""

    def __init__(self, record: NDArray[np.float64], columns: tuple[str, ...]) -> None:
        self.record = record
        self.columns = tuple(columns)
        self.n_rows = int(record.shape[0])
        self._at = {c: i for i, c in enumerate(self.columns)}

    def blocks(self, names: list[str] | tuple[str, ...], start: int = 0,
               stop: int | None = None) -> Iterator[NDArray[np.float64]]:
        stop = self.n_rows if stop is None else min(stop, self.n_rows)
        idx = [self._at[n] if n in self._at else self.index(n) for n in names]
        for a in range(start, stop, BLOCK):
            yield self.record[a:min(a + BLOCK, stop)][:, idx]


class ParquetSource(RecordSource):
    """A Parquet time series on disk, read a row group at a time."""

    def __init__(self, path: Path) -> None:
        self.path = Path(path)
        if not self.path.is_file():
            raise LogFileError(f"time series {str(self.path)!r} does not exist")
        try:
            self.file = pq.ParquetFile(self.path)
            schema = self.file.schema_arrow
        except (pa.ArrowException, OSError) as exc:
            raise LogFileError(f"time series {str(self.path)!r} is damaged: {exc}") from None
        for f in schema:
            if not (pa.types.is_floating(f.type) or pa.types.is_integer(f.type)
                    or pa.types.is_boolean(f.type)):
                raise LogFileError(f"time series {str(self.path)!r}: column {f.name!r} holds "
                                   f"{f.type}, not numbers")
        self.columns = tuple(RENAMED.get(c, c) for c in schema.names)  # an older run's names
        self._stored = dict(zip(self.columns, schema.names, strict=True))
        if "t" not in self.columns:
            raise LogFileError(f"time series {str(self.path)!r} has no 't' column")
        meta = self.file.metadata
        self.group_rows = [meta.row_group(i).num_rows for i in range(meta.num_row_groups)]
        self.n_rows = int(sum(self.group_rows))

    def blocks(self, names: list[str] | tuple[str, ...], start: int = 0,
               stop: int | None = None) -> Iterator[NDArray[np.float64]]:
        stop = self.n_rows if stop is None else min(stop, self.n_rows)
        for n in names:
            self.index(n)
        row = 0
        for g, rows in enumerate(self.group_rows):
            a, b = row, row + rows
            row = b
            if b <= start:
                continue
            if a >= stop:
                break
            try:
                table = self.file.read_row_group(g, columns=[self._stored[n] for n in names],
                                                 use_threads=False)
            except (pa.ArrowException, OSError) as exc:
                raise LogFileError(f"time series {str(self.path)!r} is damaged in rows "
                                   f"{a}-{b}: {exc}") from None
            blk = np.empty((rows, len(names)))
            for i in range(len(names)):
                blk[:, i] = _float64(table.column(i))
            yield blk[max(start - a, 0):min(stop, b) - a]


class JournalSource(RecordSource):
    """A live side's journal (:class:`~mmtele.analysis.timeseries.Journal`): raw float64 rows
    beside a JSON header that names the columns, read from disk a block at a time.

    The rows are checked against the header before anything is read: ``t`` must be finite, at
    least 0 and never fall. Rows of another width than the header's, or bytes that are no
    journal at all, fail that within a few rows; a last row that a kill cut short is dropped."""

    def __init__(self, path: Path) -> None:
        import json

        self.path = Path(path)
        head = self.path.with_name(self.path.name + ".json")
        if not head.is_file():
            raise LogFileError(f"journal header {str(head)!r} does not exist")
        try:
            info = json.loads(head.read_text(encoding="utf-8"))
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise LogFileError(f"journal header {str(head)!r} is damaged: {exc}") from None
        cols = info.get("columns") if isinstance(info, dict) else None
        if not isinstance(cols, list) or not cols or not all(isinstance(c, str) for c in cols) \
                or "t" not in cols:
            raise LogFileError(f"journal header {str(head)!r} names no columns")
        self.columns = tuple(RENAMED.get(str(c), str(c)) for c in cols)  # an older run's names
        self.meta = info.get("meta") if isinstance(info.get("meta"), dict) else {}
        if not self.path.is_file():
            raise LogFileError(f"journal {str(self.path)!r} does not exist")
        self.width = len(self.columns)
        self.n_rows = self.path.stat().st_size // (8 * self.width)
        self._at = {c: i for i, c in enumerate(self.columns)}
        self._check()

    def _read(self, a: int, b: int) -> NDArray[np.float64]:
        """Rows ``a`` to ``b`` from the file (read, not mapped: a mapped file's pages would count
        in the process's resident memory, the whole journal by the end)."""
        with self.path.open("rb") as fh:
            fh.seek(8 * self.width * a)
            flat = np.fromfile(fh, dtype="<f8", count=(b - a) * self.width)
        return flat.reshape(-1, self.width)

    def _check(self) -> None:
        ti = self._at["t"]
        prev = -np.inf
        for a in range(0, self.n_rows, BLOCK):
            t = self._read(a, min(a + BLOCK, self.n_rows))[:, ti]
            bad = ~np.isfinite(t) | (t < 0.0) | (np.diff(t, prepend=prev) < 0.0)
            if bad.any():
                row = a + int(np.argmax(bad))
                raise LogFileError(
                    f"journal {str(self.path)!r} does not match its header's "
                    f"{len(self.columns)} columns: row {row} has t = {t[row - a]!r} "
                    "(t must be finite, at least 0, and never fall)")
            prev = float(t[-1])

    def blocks(self, names: list[str] | tuple[str, ...], start: int = 0,
               stop: int | None = None) -> Iterator[NDArray[np.float64]]:
        stop = self.n_rows if stop is None else min(stop, self.n_rows)
        idx = [self._at[n] if n in self._at else self.index(n) for n in names]
        for a in range(start, stop, BLOCK):
            yield self._read(a, min(a + BLOCK, stop))[:, idx].astype(np.float64)


class OverlaySource(RecordSource):
    """A record stored in two files: ``own``'s columns, and ``borrowed`` ones read from
    ``under``, a record of the same rows. The estimators beside a run
    (:mod:`mmtele.replay.beside`) write only what they computed; the samples they were fed and
    the simulator's truth are the run's own, in its ``timeseries.parquet``, and are read from
    there rather than written twice. A column ``own`` holds is read from ``own`` (a folder of
    an older version holds them all)."""

    def __init__(self, own: RecordSource, under: RecordSource,
                 borrowed: tuple[str, ...]) -> None:
        if under.n_rows != own.n_rows:
            raise LogFileError(f"{own.n_rows} rows beside a record of {under.n_rows}: they do "
                               "not belong together")
        self.own, self.under = own, under
        self.borrowed = frozenset(c for c in borrowed if c not in own.columns
                                  and c in under.columns)
        self.columns = (*own.columns, *(c for c in borrowed if c in self.borrowed))
        self.n_rows = own.n_rows

    def blocks(self, names: list[str] | tuple[str, ...], start: int = 0,
               stop: int | None = None) -> Iterator[NDArray[np.float64]]:
        for n in names:
            self.index(n)
        mine = [n for n in names if n not in self.borrowed]
        theirs = [n for n in names if n in self.borrowed]
        row = start
        for blk in self.own.blocks(mine or ["t"], start, stop):
            low = (self.under.load(theirs, row, row + blk.shape[0]) if theirs
                   else np.empty((blk.shape[0], 0)))
            out = np.empty((blk.shape[0], len(names)))
            for j, n in enumerate(names):
                out[:, j] = low[:, theirs.index(n)] if n in self.borrowed else blk[:, mine.index(n)]
            row += blk.shape[0]
            yield out
