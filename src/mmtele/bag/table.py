"""A Parquet recording as the robot side's inputs: mmtele's own time series, or a table from
another rig with its columns mapped onto ours (``mmtele replay FILE.parquet --column
OURS=THEIRS``).

The robot side needs the time ``t`` [s] and eleven measured columns (:data:`MEASURED`, SI
units). A column the map does not name is looked up under our own name. Columns that hold no
numbers (a text label, a timestamp string) are ignored with a note, since a table from a rig
often carries them; a needed column that holds no numbers is an error. Rows stamped on the
scenario's tick grid (mmtele's own files) are taken one per tick, exactly; any other rate is put
on the grid by a zero-order hold, as a bag's messages are.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from mmtele.bag.messages import BagError
from mmtele.seam import N_SENSOR, S_F1, S_F_WRIST, S_P, S_V, S_W

MEASURED: tuple[str, ...] = ("F1_meas", "w_meas", *(f"{q}_{ax}_meas" for q in (
    "p_ee", "v_ee", "f_wrist") for ax in "xyz"))
"""The robot side's inputs, by our column name: finger force [N], grip width [m], end-effector
position [m] and velocity [m/s], and the wrist force [N], in the world frame."""

CHANNEL = {"F1_meas": S_F1, "w_meas": S_W,
           **{f"p_ee_{ax}_meas": S_P + i for i, ax in enumerate("xyz")},
           **{f"v_ee_{ax}_meas": S_V + i for i, ax in enumerate("xyz")},
           **{f"f_wrist_{ax}_meas": S_F_WRIST + i for i, ax in enumerate("xyz")}}


def parse_column_map(items: Sequence[str]) -> dict[str, str]:
    """``OURS=THEIRS`` pairs (``--column``) into a mapping; our names are checked."""
    out: dict[str, str] = {}
    for item in items:
        ours, sep, theirs = item.partition("=")
        if not sep or not theirs:
            raise BagError(f"--column {item!r}: expected OURS=THEIRS, e.g. F1_meas=finger_force")
        if ours not in ("t", *MEASURED):
            raise BagError(f"--column {item!r}: {ours!r} is not one of ours: t, "
                           + ", ".join(MEASURED))
        out[ours] = theirs
    return out


def read_table(path: Path, dt: float, column_map: dict[str, str] | None = None
               ) -> tuple[NDArray[np.float64], list[str]]:
    """The robot side's inputs ``(N, N_SENSOR)`` on the tick grid of ``dt`` [s] from the table
    at ``path``, and the notes on what was ignored."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    names = {ours: (column_map or {}).get(ours, ours) for ours in ("t", *MEASURED)}
    try:
        file = pq.ParquetFile(path)
        schema = file.schema_arrow
    except (pa.ArrowException, OSError) as exc:
        raise BagError(f"{str(path)!r} is damaged, or no Parquet file: {exc}") from None
    numeric = {f.name for f in schema if pa.types.is_floating(f.type)
               or pa.types.is_integer(f.type) or pa.types.is_boolean(f.type)}
    notes = [f"ignored the column {f.name!r} ({f.type}): not numbers" for f in schema
             if f.name not in numeric]
    missing = [f"{ours} (as {theirs!r})" if theirs != ours else ours
               for ours, theirs in names.items() if theirs not in schema.names]
    if missing:
        raise BagError(f"{str(path)!r} lacks the columns {', '.join(missing)}; it has: "
                       f"{', '.join(schema.names[:30])}; map them with --column OURS=THEIRS")
    text = [theirs for theirs in names.values() if theirs not in numeric]
    if text:
        raise BagError(f"{str(path)!r}: the columns {', '.join(map(repr, text))} hold no "
                       "numbers")
    try:
        table = file.read(columns=list(dict.fromkeys(names.values())), use_threads=False)
    except (pa.ArrowException, OSError) as exc:
        raise BagError(f"{str(path)!r} is damaged: {exc}") from None
    t = table.column(names["t"]).to_numpy(zero_copy_only=False).astype(np.float64)
    if t.size < 2 or not np.isfinite(t).all() or np.any(np.diff(t) < 0.0):
        raise BagError(f"{str(path)!r}: its time column {names['t']!r} must be finite seconds "
                       "that never fall, over at least two rows")
    cols = {ours: table.column(theirs).to_numpy(zero_copy_only=False).astype(np.float64)
            for ours, theirs in names.items() if ours != "t"}
    on_grid = np.allclose(t, t[0] + np.arange(t.size) * dt, rtol=0.0, atol=1e-9)
    if on_grid:
        y = np.empty((t.size, N_SENSOR))
        for ours, ch in CHANNEL.items():
            y[:, ch] = cols[ours]
        return y, notes
    n = int(np.floor((t[-1] - t[0]) / dt + 1e-6)) + 1
    grid = t[0] + np.arange(n) * dt
    idx = np.searchsorted(t, grid + 1e-9, side="right") - 1  # the newest row at or before
    y = np.full((n, N_SENSOR), np.nan)
    for ours, ch in CHANNEL.items():
        y[:, ch] = cols[ours][idx]
    notes.append(f"held {t.size} rows (median spacing {1e3 * float(np.median(np.diff(t))):.3g}"
                 f" ms) onto the {1e3 * dt:g} ms tick grid")
    return y, notes


__all__ = ["MEASURED", "parse_column_map", "read_table"]
