"""What every figure of a report shares: its colours and resolution, the whole run's overview
(sample by sample, or each stretch's extremes past :data:`RAW_MAX` rows), a magnified view, and
the finishing of a grid of panels. Used by :mod:`mmtele.analysis.report` and
:mod:`mmtele.analysis.beside_report`."""

from __future__ import annotations

import io
import warnings
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from numpy.typing import NDArray  # noqa: E402

from mmtele.analysis.source import RecordSource  # noqa: E402
from mmtele.analysis.summary import Record  # noqa: E402

DPI = 110
C_MEAS = "#1f77b4"
C_EST = "#d62728"
C_TRUE = "#555555"


def trace(ax: Any, t: NDArray[np.float64], v: NDArray[np.float64], binned: bool,
           **style: Any) -> None:
    """One overview curve: sample by sample, or for a binned overview (:func:`overview`) the
    band between each stretch's minimum and maximum. Agg rasterises a band as one polygon; the
    same extremes drawn as a line zig-zagging through them took memory that grew with the run
    (27 MB for 150 s, 68 MB for 1200 s)."""
    if not binned:
        ax.plot(t, v, **style)
        return
    color, lw = style.pop("color", None), style.pop("lw", 0.8)
    ax.fill_between(t[0::2], v[0::2], v[1::2], facecolor=color, edgecolor=color, linewidth=lw,
                    **style)


def save_png(fig: Any, path: Path) -> None:
    """Write ``fig`` to ``path`` as a PNG of at most 256 colours (Pillow, which matplotlib
    brings): a report's curves are a handful of colours and their antialiased edges, which a
    palette holds to the eye. At full RGBA depth ``paper``'s eight figures took 1.55 MB, in a
    palette 0.67 MB."""
    from PIL import Image

    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    buf.seek(0)
    with Image.open(buf) as im:
        im.convert("RGB").quantize(colors=256, method=Image.Quantize.MEDIANCUT).save(
            path, format="PNG", optimize=True)


def finish_grid(fig: Any, axes: Any, path: Path) -> None:
    """Label every panel's time axis, grid it, and write the figure to ``path``."""
    for ax in axes.flat:
        ax.set_xlabel("t [s]")
        ax.grid(alpha=0.3)
    fig.tight_layout()
    save_png(fig, path)
    plt.close(fig)


RAW_MAX = 20_000
"""A run of up to this many ticks is drawn sample by sample in the overview panels; a longer one
as the minimum and maximum of each of :data:`BINS` stretches (more than a figure's 1200 pixels
show), read a block at a time. The magnified views are drawn sample by sample always."""

BINS = 4000


def overview(src: RecordSource, names: tuple[str, ...]) -> Record:
    """The columns ``names`` (and ``t``) over the whole run, for the overview panels; past
    :data:`RAW_MAX` rows, each stretch's minimum and maximum in turn, with ``binned`` set."""
    cols = ("t", *names)
    if src.n_rows <= RAW_MAX:
        d = src.load(cols)
        return Record({n: d[:, i] for i, n in enumerate(cols)})
    per = -(-src.n_rows // BINS)
    lo: list[NDArray[np.float64]] = []
    hi: list[NDArray[np.float64]] = []
    carry: NDArray[np.float64] | None = None
    for blk in src.blocks(cols):
        if carry is not None:
            blk = np.vstack([carry, blk])
        n_full = blk.shape[0] // per * per
        if n_full:
            parts = blk[:n_full].reshape(-1, per, len(cols))
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)  # an all-NaN stretch
                lo.append(np.nanmin(parts, axis=1))
                hi.append(np.nanmax(parts, axis=1))
        carry = blk[n_full:] if blk.shape[0] > n_full else None
    if carry is not None and carry.shape[0]:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            lo.append(np.nanmin(carry, axis=0, keepdims=True))
            hi.append(np.nanmax(carry, axis=0, keepdims=True))
    low, high = np.concatenate(lo), np.concatenate(hi)
    both = np.empty((2 * low.shape[0], len(cols)))
    both[0::2], both[1::2] = low, high  # a line through each stretch's extremes
    both[0::2, 0] = both[1::2, 0] = 0.5 * (low[:, 0] + high[:, 0])
    out = Record({n: both[:, i] for i, n in enumerate(cols)})
    out.binned = True
    return out


def zoom(src: RecordSource, view: tuple[float, float], cols: tuple[str, ...]) -> Record:
    """The columns ``cols`` (and ``t``) sample by sample within ``view`` [s]: a magnified view."""
    a, b = view
    r0, r1 = src.rows_between(a, b)
    d = src.load(("t", *cols), r0, r1)
    return Record({n: d[:, i] for i, n in enumerate(("t", *cols))})


__all__ = ["BINS", "C_EST", "C_MEAS", "C_TRUE", "DPI", "RAW_MAX", "finish_grid", "overview",
           "trace", "zoom"]
