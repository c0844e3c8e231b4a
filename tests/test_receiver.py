"""The link's whole receive path, fuzzed: arbitrary frames under arbitrary keys go through the
guard (the tag, the session) and the compiled receiver (the wire, the rule, the ranges). Nothing
raises, and a frame is taken only if it is authentic under the side's key, of the agreed
session, fresh, and has every field in its box; a refused frame changes nothing."""

from __future__ import annotations

import math
import secrets

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from mmtele.channel.checks import box_for
from mmtele.channel.packets import KIND_COMMAND, KIND_PARAMS, CommandPacket
from mmtele.runtime.auth import Tagger
from mmtele.runtime.handshake import RobotGuard
from mmtele.runtime.transport import Inbox
from mmtele.runtime.wire import FIELDS, Receiver, encode
from mmtele.scenario import load_scenario

SC = load_scenario("live")
KEY = b"\x01" * 32
SESSION = 0xFEEDFACE_01234567
NOW = 1000.0


class _Side:
    """What a guard needs of a side: its receiver and its inbox."""

    def __init__(self) -> None:
        self.rx = Receiver(KIND_COMMAND, max_age=SC.channel.max_age,
                           box=box_for(KIND_COMMAND, SC.safety),
                           future=SC.safety.clock_tolerance)
        self.inbox = Inbox()

    def agree(self, session: int, offset: float = 0.0, uncertainty: float = 0.0) -> None:
        from mmtele.channel.receiver import rx_expect

        rx_expect(self.rx.state, session, offset, SC.safety.clock_tolerance + uncertainty)


def _fresh() -> tuple[_Side, RobotGuard]:
    side = _Side()
    side.agree(SESSION)
    guard = RobotGuard(side, Tagger(KEY), lambda _b: None, SC.link_timeout)
    guard.session = SESSION
    return side, guard


def _taken(side: _Side) -> bool:
    """What the guard let into the inbox, through the compiled receiver; True if taken."""
    ib = side.inbox
    for f in range(int(ib.idx[1]), int(ib.idx[0])):
        i = f % ib.data.shape[0]
        frame = ib.data[i, :int(min(ib.length[i], ib.data.shape[1]))].tobytes()
        if ib.length[i] > ib.data.shape[1]:
            frame += b"\x00"  # too long: the decoder refuses it by its length
        if side.rx.accept(frame, NOW) is not None:
            ib.idx[1] = ib.idx[0]
            return True
    ib.idx[1] = ib.idx[0]
    return False


floats = st.floats(allow_nan=True, allow_infinity=True, width=64)


@settings(max_examples=1500, deadline=None)
@given(key=st.one_of(st.just(KEY), st.binary(min_size=1, max_size=64)),
       session=st.one_of(st.just(SESSION), st.integers(0, 2**64 - 1)),
       kind=st.sampled_from([KIND_COMMAND, KIND_PARAMS]),
       seq=st.integers(0, 2**53), age=st.one_of(st.floats(-1e13, 1e13), st.just(0.001)),
       fields=st.lists(floats, min_size=max(FIELDS.values()), max_size=max(FIELDS.values())),
       near=st.booleans(), cut=st.integers(0, 200), flip=st.integers(0, 300))
def test_a_frame_is_taken_only_when_authentic_fresh_and_in_range(
        key: bytes, session: int, kind: int, seq: int, age: float, fields: list[float],
        near: bool, cut: int, flip: int) -> None:
    side, guard = _fresh()
    row = np.array(fields[:FIELDS[kind]], dtype=float)
    if near:  # a plausible command, so that the range check is not all that refuses
        row[CommandPacket.P:CommandPacket.P + 3] = (0.45, 0.0, 0.35)
        row[CommandPacket.V:CommandPacket.V + 3] = 0.0
        row[CommandPacket.W] = 0.05
        row[CommandPacket.WDOT:] = 0.0
    row[0], row[1] = float(seq), NOW - age
    data = bytearray(Tagger(key).seal(encode(kind, session, row)))
    untouched = flip >= len(data) and not (cut < len(data) and cut % 3 == 0)
    if flip < len(data):
        data[flip] ^= 0x5A
    if cut < len(data) and cut % 3 == 0:
        data = data[:cut]
    held_before = side.rx.rx_seq.copy(), side.rx.rx_f.copy()
    guard.on_frame(0.0, bytes(data))
    taken = _taken(side)
    box = side.rx.box
    in_box = all((math.isnan(v) and box.nan_ok[i]) or (math.isfinite(v) and
                 box.lo[i] <= v <= box.hi[i]) for i, v in enumerate(row) if i >= 2)
    if kind == KIND_COMMAND:
        in_box = in_box and float(np.linalg.norm(row[CommandPacket.V:CommandPacket.V + 3])) \
            <= box.speed
    fresh = -SC.safety.clock_tolerance <= age <= SC.channel.max_age
    if taken:
        assert key == KEY and untouched and session == SESSION and kind == KIND_COMMAND
        assert in_box and fresh
    else:
        assert np.array_equal(side.rx.rx_seq, held_before[0])
        assert np.array_equal(side.rx.rx_f, held_before[1], equal_nan=True)
    if key == KEY and untouched and session == SESSION and kind == KIND_COMMAND and in_box \
            and fresh and math.isfinite(row[1]):
        assert taken  # and every good frame is taken
    counted = sum(side.rx.rejected.values()) + side.rx.accepted
    assert counted == 1  # each frame counted once, under one reason


def test_arbitrary_bytes_under_any_key_are_counted_not_taken() -> None:
    side, guard = _fresh()
    for _ in range(2000):
        data = secrets.token_bytes(secrets.randbelow(200))
        guard.on_frame(0.0, data)
    assert side.inbox.idx[0] == 0  # nothing passed the tag
    rej = side.rx.rejected
    assert rej["bad_mac"] + rej["unauthenticated"] == 2000
