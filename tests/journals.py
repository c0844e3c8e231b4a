"""Waiting on a running side by its own clock: the rows its journal holds (the live tests time
their faults by how far a side has run, not by the wall clock, which a loaded machine
stretches)."""

from __future__ import annotations

import time
from pathlib import Path


def wait_for_rows(journal: Path, rows: int, timeout: float = 120.0) -> None:
    """Until a running side's journal holds ``rows`` ticks (or ``timeout`` [s] has passed)."""
    from mmtele.analysis.timeseries import read_journal

    deadline = time.time() + timeout
    while time.time() < deadline:
        try:
            if read_journal(journal)[0].shape[0] >= rows:
                return
        except Exception:  # noqa: BLE001 - not written yet
            pass
        time.sleep(0.05)
