"""The session handshake in one process, on a bus in memory: sessions, one operator, take-over,
clock offsets, and frames replayed from an earlier session. The sides are the live sides,
ticked by hand on clocks the test sets."""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

from mmtele.runtime.auth import Tagger
from mmtele.runtime.handshake import OperatorGuard, RobotGuard
from mmtele.runtime.sides import LiveOperatorSide, LiveRobotSide
from mmtele.scenario import load_scenario

SC = load_scenario("live")
KEY = b"\x02" * 32


class Bus:
    """Every frame put on a key reaches every guard that listens to it, when ``flush`` runs."""

    def __init__(self) -> None:
        self.queue: list[tuple[str, bytes]] = []
        self.listeners: dict[str, list[Callable[[float, bytes], None]]] = {"cmd": [],
                                                                           "params": []}
        self.log: dict[str, list[bytes]] = {"cmd": [], "params": []}

    def put(self, key: str) -> Callable[[bytes], None]:
        return lambda data: self.queue.append((key, data))

    def flush(self, rounds: int = 4) -> None:
        for _ in range(rounds):
            queue, self.queue = self.queue, []
            for key, data in queue:
                self.log[key].append(data)
                for listen in self.listeners[key]:
                    listen(time.perf_counter(), data)


def _operator(bus: Bus, clock: Callable[[], float], take_over: bool = False,
              key: bytes | None = KEY) -> tuple[LiveOperatorSide, OperatorGuard]:
    side = LiveOperatorSide(SC, 200)
    g = OperatorGuard(side, Tagger(key), bus.put("cmd"), SC.link_timeout, clock=clock,
                      log=lambda _line: None, take_over=take_over)
    bus.listeners["params"].append(g.on_frame)
    return side, g


def _robot(bus: Bus, clock: Callable[[], float],
           key: bytes | None = KEY) -> tuple[LiveRobotSide, RobotGuard]:
    side = LiveRobotSide(SC, 200)
    g = RobotGuard(side, Tagger(key), bus.put("params"), SC.link_timeout, clock=clock,
                   log=lambda _line: None)
    bus.listeners["cmd"].append(g.on_frame)
    return side, g


def _ticks(op: LiveOperatorSide, robot: LiveRobotSide, bus: Bus, k0: int, n: int, wall_op: float,
           wall_robot: float) -> None:
    """``n`` lockstep ticks; frames go out on the bus, tagged as the link's thread tags them."""
    t = Tagger(KEY)
    for k in range(k0, k0 + n):
        cmd = op.tick(k, k * 1e-3, [], wall=wall_op + k * 1e-3)
        if cmd is not None:
            bus.put("cmd")(t.seal(cmd))
        bus.flush(1)
        par = robot.tick(k, k * 1e-3, [], wall=wall_robot + k * 1e-3)
        if par is not None:
            bus.put("params")(t.seal(par))
        bus.flush(1)


def test_a_session_measures_the_clock_offset_and_refuses_the_future() -> None:
    bus = Bus()
    skew = 5.0  # the operator's clock runs 5 s ahead of the robot's
    op, og = _operator(bus, lambda: 1000.0 + skew)
    robot, rg = _robot(bus, lambda: 1000.0)
    og.poll(1000.0 + skew)
    bus.flush()
    assert og.session == rg.session == op.session == robot.session != 0
    from mmtele.channel.receiver import RX_OFFSET

    assert abs(robot.rx.rx_f[RX_OFFSET] + skew) < 1e-9  # robot minus operator
    assert abs(op.rx.rx_f[RX_OFFSET] - skew) < 1e-9
    _ticks(op, robot, bus, 0, 100, 1000.0 + skew, 1000.0)
    assert robot.rx.accepted == 100 and sum(robot.rx.rejected.values()) == 0
    assert op.rx.accepted >= 9
    # the operator's frames stamped 3 s further ahead than its clock: refused, whatever the skew
    _ticks(op, robot, bus, 100, 10, 1000.0 + skew + 3.0, 1000.0)
    assert robot.rx.rejected["future"] == 10
    _ticks(op, robot, bus, 110, 10, 1000.0 + skew, 1000.0)
    assert robot.rx.accepted == 110  # and the operator keeps control


def test_the_confirm_leaves_before_the_first_frame_of_the_session() -> None:
    """The operator's tick sends in a session as soon as the side has agreed it, from another
    thread: CONFIRM must be on the wire by then, or the robot side sees a frame before its
    session and counts it as one of another (once in a CI run, on a loaded machine)."""
    from mmtele.runtime.handshake import CONFIRM, parse

    bus = Bus()
    op, og = _operator(bus, lambda: 1000.0)
    _robot(bus, lambda: 1000.0)
    on_wire_at_agree: list[list[int]] = []
    agree = op.agree

    def watched(session: int, offset: float = 0.0, uncertainty: float = 0.0) -> None:
        kinds = [m.kind for k, d in bus.queue if k == "cmd"
                 for m in [parse(Tagger(KEY).open(d) or b"")] if m is not None]
        on_wire_at_agree.append(kinds)
        agree(session, offset, uncertainty)

    op.agree = watched  # type: ignore[method-assign]
    og.poll(1000.0)
    bus.flush()
    assert len(on_wire_at_agree) == 1 and CONFIRM in on_wire_at_agree[0]


def test_frames_from_an_earlier_session_are_refused_in_the_next() -> None:
    bus = Bus()
    op, og = _operator(bus, lambda: 1000.0)
    robot, rg = _robot(bus, lambda: 1000.0)
    og.poll(1000.0)
    bus.flush()
    _ticks(op, robot, bus, 0, 50, 1000.0, 1000.0)
    first = rg.session
    recorded = list(bus.log["cmd"][-30:])  # authentic frames of the first session
    # the operator side restarts: a new process, a new handshake, a new session
    bus.listeners["params"].clear()
    op2, og2 = _operator(bus, lambda: 1000.0)
    rg.heard_at = -1e9  # the first operator has been silent past the link timeout
    og2.poll(1000.0)
    bus.flush()
    assert rg.session == og2.session != first and rg.counts["taken_over"] == 1
    accepted = robot.rx.accepted
    for data in recorded:  # the capture played back
        rg.on_frame(time.perf_counter(), data)
    _ticks(op2, robot, bus, 50, 20, 1000.0 + 0.05, 1000.0 + 0.05)
    assert robot.rx.rejected["other_session"] >= len(recorded)
    assert robot.rx.accepted == accepted + 20  # the new operator's frames, each one


def test_one_operator_at_a_time_unless_silent_or_taking_over() -> None:
    bus = Bus()
    now = [1000.0]
    op, og = _operator(bus, lambda: now[0])
    robot, rg = _robot(bus, lambda: now[0])
    og.poll(now[0])
    bus.flush()
    _ticks(op, robot, bus, 0, 20, now[0], now[0])
    first = rg.session
    other, g2 = _operator(bus, lambda: now[0])
    g2.poll(now[0])
    bus.flush()
    assert g2.session == 0 and rg.session == first  # refused: the first drives
    assert rg.counts["second_operator_refused"] == 1 and g2.busy_said
    # the refusal names who drives, and how to take over
    assert g2.refused_by == og.op_id and f"{og.op_id:016x}" in g2.refusal()
    assert "--take-over" in g2.refusal()
    assert not np.any(other.sess)
    # a recorded HELLO played back makes no session: the robot side answers, but no CONFIRM
    # can follow without the nonce it drew
    hello = next(d for d in bus.log["cmd"] if d[:2] == b"MH")
    rg.on_frame(time.perf_counter(), hello)
    bus.flush()
    assert rg.session == first
    # the second operator asks to take over: it is let in, and that is counted
    third, g3 = _operator(bus, lambda: now[0], take_over=True)
    g3.poll(now[0])
    bus.flush()
    assert rg.session == g3.session != first and rg.counts["taken_over"] == 1
    assert any("took over" in w for w in rg.warnings)


def test_without_a_key_a_take_over_is_refused() -> None:
    # integrity tags only: any local process could ask, so the robot side does not honour it
    bus = Bus()
    now = [1000.0]
    op, og = _operator(bus, lambda: now[0], key=None)
    robot, rg = _robot(bus, lambda: now[0], key=None)
    og.poll(now[0])
    bus.flush()
    _ticks(op, robot, bus, 0, 20, now[0], now[0])
    first = rg.session
    assert first != 0
    _, g3 = _operator(bus, lambda: now[0], take_over=True, key=None)
    g3.poll(now[0])
    bus.flush()
    assert rg.session == first and g3.session == 0 and "taken_over" not in rg.counts
    assert rg.counts["second_operator_refused"] == 1 and g3.refused_by == og.op_id


def test_a_flood_of_replayed_hellos_gets_no_welcome_and_costs_no_session() -> None:
    from mmtele.runtime.handshake import WELCOME_GAP

    bus = Bus()
    now = [1000.0]
    op, og = _operator(bus, lambda: now[0])
    robot, rg = _robot(bus, lambda: now[0])
    hellos = []
    for _ in range(3):  # three HELLOs before the robot side answers (its frames were lost)
        now[0] += 0.1
        og.last_hello = -float("inf")
        og.poll(now[0])
        hellos.append(bus.queue.pop()[1])
    og.pending.clear()
    og.poll(now[0] + 0.2)  # the one that is answered
    bus.flush()
    _ticks(op, robot, bus, 0, 20, now[0], now[0])
    first, welcomes = rg.session, rg.counts["welcome_sent"]
    assert first != 0 and og.session == first
    accepted = robot.rx.accepted
    for _ in range(2000):  # the captured HELLOs played back, each many times
        for h in hellos:
            rg.on_frame(time.perf_counter(), h)
    bus.flush()
    assert rg.counts["welcome_sent"] == welcomes  # not one WELCOME for a replayed HELLO
    assert rg.counts["hello_replayed"] == 6000
    _ticks(op, robot, bus, 20, 20, now[0], now[0])
    assert rg.session == og.session == first and robot.rx.accepted == accepted + 20
    # a fresh HELLO of a second operator is answered once (BUSY), and again only after the gap
    _, g2 = _operator(bus, lambda: now[0])
    g2.poll(now[0])
    hello2 = bus.queue[-1][1]
    bus.flush()
    assert rg.counts["busy_sent"] == 1
    for _ in range(100):
        rg.on_frame(time.perf_counter(), hello2)
    assert rg.counts["busy_sent"] == 1 and rg.counts["hello_replayed"] == 6100
    now[0] += 1.5 * WELCOME_GAP
    g2.last_hello = -float("inf")
    g2.poll(now[0])
    bus.flush()
    assert rg.counts["busy_sent"] == 2


def test_a_confirm_outside_its_cookie_is_refused_and_the_robot_keeps_no_pending_table() -> None:
    from mmtele.runtime.handshake import COOKIE_LIFE

    bus = Bus()
    now = [1000.0]
    op, og = _operator(bus, lambda: now[0])
    robot, rg = _robot(bus, lambda: now[0])
    og.poll(now[0])
    bus.flush(1)  # the HELLO reaches the robot side, its WELCOME is queued
    now[0] += COOKIE_LIFE + 0.5  # the WELCOME is answered too late
    bus.flush()
    assert rg.session == 0 and rg.counts["stale"] >= 1 and not hasattr(rg, "pending")
