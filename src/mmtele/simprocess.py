"""A simulated run in a process of its own, streaming its record to disk.

``mmtele run`` simulates in a child process and analyses in the parent once the child has
exited, so the two memory peaks never add up: the child holds the compiled loop and a piece of
the run (some 330 MB, most of it numba's compiled code), the parent waits holding only the
command line's modules (some 60 MB), then reads the record back a window or a block at a time
for the metrics and the report. The child writes:

- ``timeseries.parquet``, a row group at a time (:class:`~mmtele.analysis.timeseries.
  TimeseriesWriter`), and the bag if asked;
- on its standard output, one JSON line each: ``["compiling"]`` first if numba has yet to
  compile the loop, ``["progress", ticks]`` after each chunk, then
  ``["beside"]`` when the estimators beside (:mod:`mmtele.replay.beside`) start over the
  samples just written, ``["done", counters, wall_s]``, ``["interrupted", counters, ticks]``
  (SIGINT or SIGTERM: the rows so far are in the file, readable) or
  ``["error", message, disk_full]``.

The child is ``python -m mmtele.simprocess RUN_DIR [--bag]``: it reads the resolved scenario the
parent wrote into the folder, and shares nothing else with it (no multiprocessing, whose
resource tracker would be a third process).
"""

from __future__ import annotations

import errno
import json
import os
import signal
import subprocess
import sys
import threading
from pathlib import Path
from typing import Any

PIECE_TICKS = 4096
"""Ticks between the child's reports (the simulation's buffer,
:data:`mmtele.simulation.tapes.PIECE`)."""

_FULL = (errno.ENOSPC, errno.EFBIG, errno.EDQUOT)


class _Pipe:
    """The child's side: JSON lines on standard output. Once the parent is gone (a broken pipe)
    there is nobody to tell: the lines go nowhere, and the run stops as on SIGTERM
    (:func:`_watch_parent`)."""

    gone = False

    def send(self, msg: tuple[Any, ...]) -> None:
        if self.gone:
            return
        try:
            sys.stdout.write(json.dumps(msg) + "\n")
            sys.stdout.flush()
        except (BrokenPipeError, ValueError):  # ValueError: stdout already closed
            self.gone = True
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, sys.stdout.fileno())  # nor a complaint at exit


def _watch_parent() -> None:
    """End this child when its parent dies, however it died (``kill -9`` included): the parent
    holds the write end of this process's standard input and never writes to it, so the read
    returns only when the kernel closes it with the parent. Then the run stops as on SIGTERM:
    the rows so far stay readable and the folder stays ``incomplete`` (only the parent marks it
    complete). A pipe rather than Linux's ``PR_SET_PDEATHSIG``, which fires on the death of the
    parent's thread, not process, and exists on Linux alone."""
    def wait() -> None:
        # os.read on the descriptor, not sys.stdin: a daemon thread blocked inside a buffered
        # reader holds its lock, and the interpreter's exit would abort on it
        try:
            while os.read(0, 4096):
                pass
        except OSError:
            pass
        os.kill(os.getpid(), signal.SIGTERM)

    threading.Thread(target=wait, name="parent-watch", daemon=True).start()


def simulate_into(run_dir: str, bag: bool, conn: Any, view: bool = False) -> None:
    """The child's work: simulate the scenario in ``run_dir`` into it, telling ``conn``; with
    ``view``, in MuJoCo's interactive viewer too (``robot.backend: mujoco``)."""
    from mmtele.analysis.timeseries import SCENARIO, TIMESERIES, TimeseriesWriter, read_scenario
    from mmtele.backends.registry import load, robot_kind
    from mmtele.errors import MmteleError
    from mmtele.heap import fix_mmap_threshold
    from mmtele.record import COLUMNS
    from mmtele.simulation import build

    fix_mmap_threshold()  # the record's pieces, mapped and unmapped, not holes in the heap
    main = threading.current_thread() is threading.main_thread()
    if main:  # a child of its own; in a sweep's worker thread the worker's signals stand
        signal.signal(signal.SIGINT, signal.default_int_handler)
        signal.signal(signal.SIGTERM, _interrupt)  # the parent's request to stop
    folder = Path(run_dir)
    sc = read_scenario(folder / SCENARIO)
    cols = tuple(COLUMNS)
    writer = None
    kind = robot_kind(sc)
    if kind.simulation is not None:  # an engine of its own
        if kind.before_import is not None:
            if view:
                os.environ.setdefault("MUJOCO_GL", "glfw")  # the viewer's, on the display
            load(kind.before_import)()  # its rendering backend, before the engine is imported
        conn.send(("preparing",))
        sim: Any = load(kind.simulation)(sc)
    else:
        sim = build(sc, keep=False)
    try:
        writer = TimeseriesWriter(folder / TIMESERIES, cols)
        series = [writer]  # what sink writes into, emptied once the run is written
        recorder = None
        chunk = PIECE_TICKS
        if bag:
            from mmtele.bag.writer import BagRecorder

            recorder = BagRecorder(folder / "bag", sc.dt, custom_data={
                "mmtele_scenario": (folder / SCENARIO).read_text(encoding="utf-8")})
            chunk = recorder.split_ticks * max(1, chunk // recorder.split_ticks)  # whole files
        written = [0]

        def sink(rows: Any) -> None:  # each piece to disk as soon as it has run
            series[0].append(rows)
            if recorder is not None:
                recorder.write_rows(written[0], rows, cols)
            written[0] += rows.shape[0]

        if kind.compiled and not compiled_loop_cached():
            conn.send(("compiling",))
        extra: dict[str, Any] = ({"frames_into": folder, "view": view}
                                 if kind.stills else {})
        result = sim.run(chunk_ticks=chunk, progress=lambda n: conn.send(("progress", n)),
                         sink=sink, **extra)
        writer.close()
        writer = recorder = None  # their buffers freed before the estimators beside
        series.clear()
        counters = dict(result.counters)
        if sc.estimation.beside is not None:
            from mmtele.replay.beside import run_beside

            conn.send(("beside",))
            counters["beside"] = run_beside(folder, sc, TIMESERIES)
        conn.send(("done", counters, result.wall_s))
    except KeyboardInterrupt:
        if main:
            signal.signal(signal.SIGINT, signal.SIG_IGN)  # one interrupt: now keep what ran
            signal.signal(signal.SIGTERM, signal.SIG_IGN)
        if writer is not None:
            writer.abort()  # the rows so far: a readable, shorter recording
        conn.send(("interrupted", sim.counters(), int(sim.k)))
    except Exception as exc:  # noqa: BLE001 - to the parent as one line, never a traceback
        if writer is not None:
            writer.abort()
        code = getattr(exc, "errno", None) or getattr(exc.__context__, "errno", None)
        text = " ".join(str(exc).split())
        if not isinstance(exc, OSError | MmteleError):
            text = f"the simulation failed: {type(exc).__name__}: {text}"
        conn.send(("error", text, code in _FULL or "No space" in text or "too large" in text))


COMPILING = ("compiling the simulation's loops (numba): once per install or code change, about "
             "a minute on a quiet 2-core machine, longer on a busy one; later runs load them "
             "from the cache in a second or two")
"""What the first run says while it waits. From an empty cache on the 2-core development
machine, quiet, the whole first ``mmtele run paper --set duration=10`` took 67 s, of which the
fused loop's compile 56 s (``python benchmarks/compile_profile.py``: 32 s of it in LLVM, 35 s
inside the robot side's processing, which holds every estimator because the method is chosen at
run time); 104-109 s and 1.5-2.5 min were measured on a busier machine."""


PREPARING = ("MuJoCo: the arm grasps the object from its support and lifts it (3.5 s of "
             "simulated time) before the run starts")
BESIDE = ("now the estimators beside (estimation.beside) over the same samples, then the "
          "analysis")


def compiled_loop_cached() -> bool:
    """Whether numba's cache holds the simulation loop for its present source (numba stamps a
    cache with a hash of the source file): if not, the first chunk compiles it, which a user
    should be told, as the progress bar sits at 0 % meanwhile."""
    from mmtele.simulation.loop import run_ticks

    try:  # numba has no public API for this; its index loader returns {} for a stale index
        return bool(run_ticks._cache._cache_file._load_index())  # type: ignore[attr-defined]
    except Exception:  # noqa: BLE001 - no cache, or another numba: say nothing wrong
        return True


def _interrupt(signum: int, frame: Any) -> None:
    raise KeyboardInterrupt


class _Collect:
    """:func:`simulate_into`'s messages kept, in this process: the last that is not progress."""

    def __init__(self) -> None:
        self.last: tuple[Any, ...] | None = None

    def send(self, msg: tuple[Any, ...]) -> None:
        if msg[0] not in ("progress", "compiling", "preparing", "beside"):
            self.last = msg


def simulate_here(run_dir: Path, bag: bool) -> tuple[str, Any, Any]:
    """:func:`simulate_into` in this process (a sweep's worker, which already has the compiled
    code loaded); returns its last message as :func:`simulate` does."""
    conn = _Collect()
    simulate_into(str(run_dir), bag, conn)
    if conn.last is None:
        return ("error", "the simulation ended without a result", False)
    if conn.last[0] == "interrupted":
        raise KeyboardInterrupt
    return conn.last


def simulate(run_dir: Path, bag: bool, progress: Any = None,
             view: bool = False) -> tuple[str, Any, Any]:
    """Run :func:`simulate_into` in a child process and wait for it; returns the child's last
    message (``done``, ``interrupted`` or ``error``), or ``("error", ..., False)`` if it died.
    A KeyboardInterrupt here (a terminal's Ctrl-C, or ``progress`` raising it) stops the child,
    waits for what it kept, and raises :class:`Interrupted` with its last message."""
    cmd = [sys.executable, "-m", "mmtele.simprocess", str(run_dir), *(["--bag"] if bag else []),
           *(["--view"] if view else [])]
    # (its standard input is a pipe this process never writes to: the child watches it for
    # this process's death, _watch_parent)
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stdin=subprocess.PIPE, text=True)
    assert proc.stdout is not None and proc.stdin is not None
    last: tuple[str, Any, Any] | None = None

    def read(lines: Any, report: bool) -> tuple[str, Any, Any] | None:
        got = None
        for line in lines:
            try:
                msg = json.loads(line)
            except json.JSONDecodeError:
                continue
            if msg[0] == "progress":
                if report and progress is not None:
                    progress(msg[1])
            elif msg[0] == "compiling":
                print(f"mmtele: {COMPILING}", file=sys.stderr, flush=True)
            elif msg[0] == "preparing":
                print(f"mmtele: {PREPARING}", file=sys.stderr, flush=True)
            elif msg[0] == "beside":
                if report and progress is not None:
                    print(f"\nmmtele: {BESIDE}", file=sys.stderr, flush=True)
            else:
                got = tuple(msg)
        return got

    try:
        last = read(proc.stdout, True)
    except KeyboardInterrupt:  # stop the child (a terminal's SIGINT reached it too), then wait
        if proc.poll() is None:
            proc.send_signal(signal.SIGTERM)
        while True:
            try:
                last = read(proc.stdout, False) or last
                proc.wait()
                break
            except KeyboardInterrupt:
                continue
        proc.stdin.close()
        raise Interrupted(last) from None
    proc.wait()
    proc.stdin.close()
    if last is None:
        return ("error", f"the simulation process died (exit code {proc.returncode}; out of "
                "memory?)", False)
    return last


def _main() -> None:
    _watch_parent()
    try:
        simulate_into(sys.argv[1], "--bag" in sys.argv[2:], _Pipe(),
                      view="--view" in sys.argv[2:])
    except KeyboardInterrupt:  # stopped before the run began: nothing written to keep
        sys.exit(130)


class Interrupted(KeyboardInterrupt):
    """SIGINT during the run, with the child's last message (None if it said nothing)."""

    def __init__(self, last: tuple[str, Any, Any] | None) -> None:
        super().__init__()
        self.last = last


if __name__ == "__main__":
    _main()
