"""A simulated run in a process of its own, streaming its record to disk.

``mmtele run`` simulates in a child process and analyses in the parent once the child has
exited, so the two memory peaks never add up: the child holds the compiled loop and a piece of
the run (some 330 MB, most of it numba's compiled code), the parent waits holding only the
command line's modules (some 60 MB), then reads the record back a window or a block at a time
for the metrics and the report. The child writes:

- ``timeseries.parquet``, a row group at a time (:class:`~mmtele.analysis.timeseries.
  TimeseriesWriter`), and the bag if asked;
- on the pipe: ``("progress", ticks)`` after each chunk, then ``("done", counters, wall_s)``,
  ``("interrupted", counters, ticks)`` (SIGINT: the rows so far are in the file, readable) or
  ``("error", message, disk_full)``.

The child is started with ``spawn``, so it shares nothing with the parent but the scenario (as a
mapping) and the folder.
"""

from __future__ import annotations

import errno
import multiprocessing as mp
import os
import signal
from pathlib import Path
from typing import Any

PIECE_TICKS = 4096
"""Ticks between the child's reports (the simulation's buffer,
:data:`mmtele.simulation.tapes.PIECE`)."""

_FULL = (errno.ENOSPC, errno.EFBIG, errno.EDQUOT)


def simulate_into(data: dict[str, Any], run_dir: str, bag: bool, conn: Any) -> None:
    """The child's work: simulate the scenario ``data`` into ``run_dir``, telling ``conn``."""
    from mmtele.analysis.timeseries import SCENARIO, TIMESERIES, TimeseriesWriter
    from mmtele.errors import MmteleError
    from mmtele.scenario import scenario_from_dict
    from mmtele.simulation import build
    from mmtele.simulation.record import COLUMNS

    signal.signal(signal.SIGINT, signal.default_int_handler)
    signal.signal(signal.SIGTERM, _interrupt)  # the parent's request to stop
    folder = Path(run_dir)
    sc = scenario_from_dict(data)
    cols = tuple(COLUMNS)
    sim = build(sc, keep=False)
    writer = None
    try:
        writer = TimeseriesWriter(folder / TIMESERIES, cols)
        recorder = None
        chunk = PIECE_TICKS
        if bag:
            from mmtele.bag.writer import BagRecorder

            recorder = BagRecorder(folder / "bag", sc.dt, custom_data={
                "mmtele_scenario": (folder / SCENARIO).read_text(encoding="utf-8")})
            chunk = recorder.split_ticks * max(1, chunk // recorder.split_ticks)  # whole files
        written = [0]

        def sink(rows: Any) -> None:  # each piece to disk as soon as it has run
            writer.append(rows)
            if recorder is not None:
                recorder.write_rows(written[0], rows, cols)
            written[0] += rows.shape[0]

        result = sim.run(chunk_ticks=chunk, progress=lambda n: conn.send(("progress", n)),
                         sink=sink)
        writer.close()
        conn.send(("done", result.counters, result.wall_s))
    except KeyboardInterrupt:
        signal.signal(signal.SIGINT, signal.SIG_IGN)  # one interrupt: now keep what ran
        signal.signal(signal.SIGTERM, signal.SIG_IGN)
        if writer is not None:
            writer.abort()  # the rows so far: a readable, shorter recording
        conn.send(("interrupted", sim.counters(), int(sim.k)))
    except (OSError, MmteleError) as exc:
        if writer is not None:
            writer.abort()
        code = getattr(exc, "errno", None) or getattr(exc.__context__, "errno", None)
        conn.send(("error", " ".join(str(exc).split()), code in _FULL or "No space" in str(exc)
                   or "too large" in str(exc)))


def _interrupt(signum: int, frame: Any) -> None:
    raise KeyboardInterrupt


def simulate(data: dict[str, Any], run_dir: Path, bag: bool,
             progress: Any = None) -> tuple[str, Any, Any]:
    """Run :func:`simulate_into` in a child process and wait for it; returns the child's last
    message (``done``, ``interrupted`` or ``error``), or ``("error", ..., False)`` if it died."""
    ctx = mp.get_context("spawn")
    parent, child = ctx.Pipe(duplex=False)
    proc = ctx.Process(target=simulate_into, args=(data, str(run_dir), bag, child),
                       name="mmtele-simulation")
    proc.start()
    child.close()
    last: tuple[str, Any, Any] | None = None
    try:
        while True:
            try:
                msg = parent.recv()
            except EOFError:
                break
            if msg[0] == "progress":
                if progress is not None:
                    progress(msg[1])
            else:
                last = msg
    except KeyboardInterrupt:  # stop the child (a terminal's SIGINT reached it too), then wait
        if proc.is_alive() and proc.pid is not None:
            os.kill(proc.pid, signal.SIGTERM)
        while True:
            try:
                msg = parent.recv()
            except (EOFError, KeyboardInterrupt):
                break
            if msg[0] != "progress":
                last = msg
        proc.join()
        raise Interrupted(last) from None
    proc.join()
    if last is None:
        return ("error", f"the simulation process died (exit code {proc.exitcode}; out of "
                "memory?)", False)
    return last


class Interrupted(KeyboardInterrupt):
    """SIGINT during the run, with the child's last message (None if it said nothing)."""

    def __init__(self, last: tuple[str, Any, Any] | None) -> None:
        super().__init__()
        self.last = last
