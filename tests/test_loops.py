"""The sides' compiled loops, in one process: two threads joined by a link in memory. What goes
out of one side's loop arrives in the other's inbox, bad frames included."""

from __future__ import annotations

import threading
import time
from pathlib import Path

import numpy as np

from mmtele.analysis.timeseries import Journal, read_journal
from mmtele.record import COLUMNS
from mmtele.runtime.sides import LiveOperatorSide, LiveRobotSide, pair, run_side, warm_up
from mmtele.runtime.transport import Inbox, Outbox, OutboxSender
from mmtele.runtime.wire import FIELDS, KIND_COMMAND, encode
from mmtele.scenario import load_scenario


class MemoryLink:
    """A side's link whose frames go straight into the other side's inbox, from the same kind
    of sending thread a Zenoh link runs; ``garbage`` frames are slipped in first."""

    def __init__(self, peer: Inbox, garbage: list[bytes] | None = None) -> None:
        self.peer, self.garbage, self.sent = peer, list(garbage or []), 0
        self.sender: OutboxSender | None = None

    def attach(self, _name: str, outbox: Outbox, _send: object = None) -> None:
        self.sender = OutboxSender(outbox, self._send)

    def _send(self, data: bytes) -> None:
        while self.garbage:
            self.peer.push(time.perf_counter(), self.garbage.pop())
        self.peer.push(time.perf_counter(), data)
        self.sent += 1

    def close(self) -> None:
        if self.sender is not None:
            self.sender.close()


def test_both_compiled_loops_talk_and_refuse_bad_frames(tmp_path: Path) -> None:
    sc = load_scenario("live")
    warm_up(sc)  # compiled before the threads start, as a side does before its clock runs
    n = 2000
    op, robot = pair(LiveOperatorSide(sc, n), LiveRobotSide(sc, n))
    long = encode(KIND_COMMAND, 1, np.zeros(FIELDS[KIND_COMMAND])) + bytes(400)  # over the ring's
    bad = [b"", b"MM\x01", bytes(130), long]  # truncated, truncated, magic, length
    op_link, robot_link = MemoryLink(robot.inbox, bad), MemoryLink(op.inbox)
    journal = Journal(tmp_path / "robot.rows", tuple(COLUMNS))
    start = time.time() + 0.2
    clocks = {}
    threads = [threading.Thread(target=lambda: clocks.__setitem__(
                   "op", run_side(op, op_link, n, start_at=start, send=op_link._send))),
               threading.Thread(target=lambda: clocks.__setitem__(
                   "robot", run_side(robot, robot_link, n, start_at=start, journal=journal,
                                     send=robot_link._send)))]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=60)
    op_link.close()
    robot_link.close()
    journal.close()
    assert clocks["op"].n == n and clocks["robot"].n == n
    assert op_link.sent == n  # a command every tick
    assert robot_link.sent == robot.seq == robot.summary()["params_sent"] \
        == n // robot.side.send.pol.period
    # every good command taken once, each bad one named
    rej = robot.rx.rejected
    assert (rej["truncated"], rej["magic"], rej["length"]) == (2, 1, 1)
    # and no frame went missing: each one pushed was read and taken or refused by name, lost to
    # the ring's overrun, or came after the robot side's last tick (by the ring's own counters;
    # how the two threads interleave is the scheduler's)
    written, read, lost = (int(v) for v in robot.inbox.idx)
    assert written == op_link.sent + len(bad)
    assert robot.rx.accepted + sum(rej.values()) == read - lost
    assert robot.rx.accepted > 0 and op.rx.accepted > 0
    # the robot side followed the operator and estimated; the journal holds every row
    assert np.isfinite(robot.rec[-1, COLUMNS.index("K_hat")])
    rows, _ = read_journal(tmp_path / "robot.rows")
    assert rows.shape[0] == n
    assert np.array_equal(rows, robot.rec, equal_nan=True)


def test_an_inbox_overrun_is_counted_not_misread() -> None:
    sc = load_scenario("live")
    op, robot = pair(LiveOperatorSide(sc, 3), LiveRobotSide(sc, 3))
    frames = [op.tick(k, 1.0 + 1e-3 * k, []) for k in range(3)]
    for _ in range(robot.inbox.data.shape[0] + 10):  # more than the ring holds, between ticks
        robot.inbox.push(2.0, frames[0])
    robot.inbox.push(2.0, frames[2])
    robot.tick(0, 2.0, [])
    assert robot.inbox.overrun == 11
    cap = robot.inbox.data.shape[0]  # the newest cap frames are read: cap - 1 copies, then seq 2
    assert robot.rx.accepted == 2 and robot.rx.rejected["duplicate"] == cap - 2
    assert robot.rx.last_seq == 2
