"""A run's time series for a lab's own tools: CSV, a MATLAB ``.mat`` file, or Parquet.

``mmtele export RUN_DIR --format csv|mat|parquet`` reads the run folder's ``timeseries.parquet``
(or a live side's ``robot.parquet`` / ``operator.parquet``, or any Parquet time series) a row
group at a time and writes:

- **CSV**: a header line of column names and one of their units (``--no-units``: names only),
  then one line per tick; numbers as Python writes a float (``repr``, which reads back to the
  same double: a column the Parquet stores as float32 is written as the double it widens to),
  NaN as an empty field. pandas reads it with ``read_csv(path, skiprows=[1])``; MATLAB with
  ``readtable(path, 'VariableUnitsLine', 2)``. The meanings are ``docs/columns.md``'s.
- **MAT** (version 5, through :func:`scipy.io.savemat`, compressed): one variable per column, a
  double vector of the run's length, under its column name, and ``units``, a struct of each
  column's unit. MATLAB reads it with ``load``; a version-5 variable holds at most 2 GB, some
  268 million ticks.
- **Parquet**: the columns and rows asked for, in the run's own types and with each column's
  unit in its field's metadata, as mmtele writes a run.

``--columns a,b`` keeps those columns only (``t`` always); ``--start`` and ``--end`` [s] keep the
ticks between. Nothing is written under a name that exists unless ``--force``; a failed export
leaves no partial file.
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Any

import numpy as np

from mmtele.analysis.source import ParquetSource
from mmtele.errors import LogFileError
from mmtele.record import UNITS

FORMATS = ("csv", "mat", "parquet")


def series_source(path: Path) -> ParquetSource:
    path = Path(path)
    if path.is_dir():
        for name in ("timeseries.parquet", "robot.parquet", "operator.parquet"):
            if (path / name).is_file():
                return ParquetSource(path / name)
        raise LogFileError(f"{str(path)!r} holds no time series (timeseries.parquet, "
                           "robot.parquet or operator.parquet)")
    return ParquetSource(path)


def pick_columns(src: ParquetSource, wanted: list[str] | None) -> tuple[str, ...]:
    if not wanted:
        return src.columns
    unknown = [c for c in wanted if c not in src.columns]
    if unknown:
        raise LogFileError(f"no column {', '.join(unknown)} in {str(src.path)!r} "
                           "(docs/columns.md lists them)")
    return ("t", *[c for c in wanted if c != "t"])


def _field(v: float) -> str:
    return "" if math.isnan(v) else repr(float(v))


def rows_in(src: ParquetSource, start: float | None, end: float | None) -> tuple[int, int]:
    """The rows of the ticks from ``start`` to ``end`` [s] (the whole run if neither)."""
    for name, v in (("--start", start), ("--end", end)):
        if v is not None and not math.isfinite(v):
            raise LogFileError(f"{name} {v}: give a time in seconds")
    if start is not None and end is not None and not start < end:
        raise LogFileError(f"--start {start} s is not before --end {end} s")
    if start is None and end is None:
        return 0, src.n_rows
    r0, r1 = src.rows_between(-math.inf if start is None else start,
                              math.inf if end is None else end)
    if r1 <= r0:
        raise LogFileError(f"no tick of {str(src.path)!r} lies between {start} s and {end} s")
    return r0, r1


def export(source: Path, fmt: str, out: Path | None = None,
           columns: list[str] | None = None, units: bool = True, force: bool = False,
           start: float | None = None, end: float | None = None) -> Path:
    """Write ``source``'s time series as ``fmt`` (:data:`FORMATS`) to ``out`` (default: beside
    it, ``timeseries.csv``, ``.mat`` or ``-export.parquet``), the columns ``columns`` (all if
    None) over the ticks from ``start`` to ``end`` [s]; returns the file written."""
    if fmt not in FORMATS:
        raise LogFileError(f"--format {fmt!r}: one of {', '.join(FORMATS)}")
    src = series_source(source)
    names = pick_columns(src, columns)
    r0, r1 = rows_in(src, start, end)
    if out is None:
        out = (src.path.with_name(src.path.stem + "-export.parquet") if fmt == "parquet"
               else src.path.with_suffix(f".{fmt}"))
    out = Path(out)
    if out.exists() and not force:
        raise LogFileError(f"{str(out)!r} exists: give another --out, or --force to replace it")
    if out.resolve() == src.path.resolve():
        raise LogFileError(f"--out {str(out)!r} is the time series being read")
    part = out.with_name(out.name + ".part")
    try:
        if fmt == "csv":
            with part.open("w", encoding="utf-8", newline="\n") as fh:
                fh.write(",".join(names) + "\n")
                if units:
                    fh.write(",".join(UNITS.get(n, "") for n in names) + "\n")
                for blk in src.blocks(names, r0, r1):
                    fh.writelines(",".join(_field(v) for v in row) + "\n" for row in blk)
        elif fmt == "parquet":
            import pyarrow.parquet as pq

            table = pq.read_table(src.path, columns=list(names)).slice(r0, r1 - r0)
            pq.write_table(table, part, compression="zstd")
        else:
            from scipy.io import savemat

            data = src.load(names, r0, r1)
            mat: dict[str, Any] = {n: np.ascontiguousarray(data[:, i]) for i, n in enumerate(names)}
            mat["units"] = {n: UNITS.get(n, "") for n in names}
            savemat(part, mat, appendmat=False, do_compression=True, oned_as="column")
        os.replace(part, out)
    except BaseException:
        part.unlink(missing_ok=True)
        raise
    return out


__all__ = ["FORMATS", "export", "pick_columns", "rows_in", "series_source"]
