"""A run's time series for a lab's own tools: CSV, or a MATLAB ``.mat`` file.

``mmtele export RUN_DIR --format csv|mat`` reads the run folder's ``timeseries.parquet`` (or a
live side's ``slave.parquet`` / ``master.parquet``, or any Parquet time series) a row group at a
time and writes:

- **CSV**: one header line of column names, then one line per tick; numbers as Python writes a
  float (``repr``, which reads back to the same double: a column the Parquet stores as float32
  is written as the double it widens to), NaN as an empty field. The units and
  meanings are ``docs/columns.md``'s; ``--units`` adds them as a second header line.
- **MAT** (version 5, through :func:`scipy.io.savemat`): one variable per column, a double
  vector of the run's length, under its column name, and ``units``, a struct of each column's
  unit. MATLAB reads it with ``load``; a version-5 variable holds at most 2 GB, some 268
  million ticks.

``--columns a,b`` keeps those columns only (``t`` always). Nothing is written under a name that
exists unless ``--force``; a failed export leaves no partial file.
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

FORMATS = ("csv", "mat")


def _source(path: Path) -> ParquetSource:
    path = Path(path)
    if path.is_dir():
        for name in ("timeseries.parquet", "slave.parquet", "master.parquet"):
            if (path / name).is_file():
                return ParquetSource(path / name)
        raise LogFileError(f"{str(path)!r} holds no time series (timeseries.parquet, "
                           "slave.parquet or master.parquet)")
    return ParquetSource(path)


def _columns(src: ParquetSource, wanted: list[str] | None) -> tuple[str, ...]:
    if not wanted:
        return src.columns
    unknown = [c for c in wanted if c not in src.columns]
    if unknown:
        raise LogFileError(f"no column {', '.join(unknown)} in {str(src.path)!r} "
                           "(docs/columns.md lists them)")
    return ("t", *[c for c in wanted if c != "t"])


def _field(v: float) -> str:
    return "" if math.isnan(v) else repr(float(v))


def export(source: Path, fmt: str, out: Path | None = None,
           columns: list[str] | None = None, units: bool = False,
           force: bool = False) -> Path:
    """Write ``source``'s time series as ``fmt`` (``csv`` or ``mat``) to ``out`` (default:
    beside it, ``timeseries.csv`` or ``timeseries.mat``); returns the file written."""
    if fmt not in FORMATS:
        raise LogFileError(f"--format {fmt!r}: one of {', '.join(FORMATS)}")
    src = _source(source)
    names = _columns(src, columns)
    out = Path(out) if out is not None else src.path.with_suffix(f".{fmt}")
    if out.exists() and not force:
        raise LogFileError(f"{str(out)!r} exists: give another --out, or --force to replace it")
    part = out.with_name(out.name + ".part")
    try:
        if fmt == "csv":
            with part.open("w", encoding="utf-8", newline="\n") as fh:
                fh.write(",".join(names) + "\n")
                if units:
                    fh.write(",".join(UNITS.get(n, "") for n in names) + "\n")
                for blk in src.blocks(names):
                    fh.writelines(",".join(_field(v) for v in row) + "\n" for row in blk)
        else:
            from scipy.io import savemat

            data = src.load(names)
            mat: dict[str, Any] = {n: np.ascontiguousarray(data[:, i]) for i, n in enumerate(names)}
            mat["units"] = {n: UNITS.get(n, "") for n in names}
            savemat(part, mat, appendmat=False, do_compression=True, oned_as="column")
        os.replace(part, out)
    except BaseException:
        part.unlink(missing_ok=True)
        raise
    return out


__all__ = ["FORMATS", "export"]
