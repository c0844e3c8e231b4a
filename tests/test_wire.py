"""The wire format: round trips, every named rejection, the receiver's rules, and a fuzzer that
feeds the decoder arbitrary and mutated bytes."""

from __future__ import annotations

import struct
import zlib

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mmtele.channel.receiver import rx_expect
from mmtele.errors import PacketError
from mmtele.runtime.wire import (
    FIELDS,
    KIND_COMMAND,
    KIND_FORCES,
    KIND_PARAMS,
    WIRE_VERSION,
    Receiver,
    WireError,
    crc32,
    decode,
    encode,
    frame_size,
)


def _row(kind: int, seq: int, stamp: float, seed: int = 0) -> np.ndarray:
    row = np.random.default_rng(seed).normal(size=FIELDS[kind])
    row[0], row[1] = seq, stamp
    return row


@pytest.mark.parametrize("kind", [KIND_COMMAND, KIND_PARAMS, KIND_FORCES])
def test_frames_round_trip_to_the_bit(kind: int) -> None:
    row = _row(kind, 123456789, 17.25)
    row[5] = np.nan  # a field the robot side has not assessed
    data = encode(kind, 0xCAFE, row)
    assert len(data) == frame_size(kind)
    f = decode(data)
    assert (f.kind, f.session, f.seq, f.stamp) == (kind, 0xCAFE, 123456789, 17.25)
    assert np.array_equal(f.row, row, equal_nan=True)


@settings(max_examples=300, deadline=None)
@given(st.binary(max_size=300))
def test_the_compiled_checksum_is_zlibs(data: bytes) -> None:
    buf = np.frombuffer(data + b"\x00", dtype=np.uint8).copy()
    assert crc32(buf, len(data)) == zlib.crc32(data)


@pytest.mark.parametrize("kind", [KIND_COMMAND, KIND_PARAMS, KIND_FORCES])
def test_the_frame_layout_is_the_documented_one(kind: int) -> None:
    row = _row(kind, 2**40 + 3, -1.5, seed=kind)
    n = FIELDS[kind]
    body = struct.pack("<2sBBQQdH", b"MM", WIRE_VERSION, kind, 0xDEADBEEF_12345678, 2**40 + 3, -1.5,
                       n - 2) + row[2:n].astype("<f8").tobytes()
    assert encode(kind, 0xDEADBEEF_12345678, row) == body + struct.pack("<I", zlib.crc32(body))


def test_each_bad_frame_is_named() -> None:
    good = encode(KIND_PARAMS, 1, _row(KIND_PARAMS, 5, 1.0))
    cases = {
        "truncated": good[:-1],
        "magic": b"XX" + good[2:],
        "version": good[:2] + bytes([WIRE_VERSION + 1]) + good[3:],
        "kind": good[:3] + bytes([9]) + good[4:],
        "checksum": good[:40] + bytes([good[40] ^ 0x01]) + good[41:],
        "length": good + b"\x00",
    }
    for reason, data in cases.items():
        with pytest.raises(WireError) as exc:
            decode(data)
        assert exc.value.reason == reason
    with pytest.raises(WireError, match="stamp"):
        decode(encode(KIND_PARAMS, 1, _row(KIND_PARAMS, 5, float("inf"))))


def test_the_receiver_keeps_the_newest_and_counts_the_rest() -> None:
    rx = Receiver(KIND_PARAMS, max_age=1.0)
    f = [encode(KIND_PARAMS, 7, _row(KIND_PARAMS, s, 0.1 * s)) for s in range(6)]
    assert rx.accept(f[2], now=0.3) is not None
    assert rx.accept(f[2], now=0.3) is None  # the same again
    assert rx.accept(f[1], now=0.3) is None  # older
    assert rx.accept(f[3], now=2.0) is None  # stamped 0.3 s, received at 2 s: late
    assert rx.accept(encode(KIND_COMMAND, 7, _row(KIND_COMMAND, 9, 0.4)), now=0.4) is None
    assert rx.accept(f[4], now=0.45) is not None
    # a handshake agrees a new session: its first frame is taken at once, sequence from 0
    rx_expect(rx.state, 8)
    assert rx.accept(encode(KIND_PARAMS, 8, _row(KIND_PARAMS, 0, 0.5)), now=0.5) is not None
    # a capture of the first session played back later: refused
    assert rx.accept(f[5], now=0.55) is None
    assert rx.accepted == 3
    assert rx.rejected["duplicate"] == 1 and rx.rejected["out_of_order"] == 1
    assert rx.rejected["late"] == 1 and rx.rejected["wrong_kind"] == 1
    assert rx.rejected["other_session"] == 1


@settings(max_examples=3000, deadline=None)
@given(st.binary(max_size=200))
def test_arbitrary_bytes_never_crash_the_decoder(data: bytes) -> None:
    try:
        decode(data)
    except PacketError:
        pass
    rx = Receiver(KIND_COMMAND)
    assert rx.accept(data, now=0.0) is None or len(data) == frame_size(KIND_COMMAND)


@settings(max_examples=3000, deadline=None)
@given(st.sampled_from([KIND_COMMAND, KIND_PARAMS, KIND_FORCES]), st.integers(0, 2**63),
       st.floats(allow_nan=False, allow_infinity=False), st.data())
def test_mutated_frames_are_rejected_not_misread(kind: int, seq: int, stamp: float,
                                                  data: st.DataObject) -> None:
    row = _row(kind, 0, stamp)
    row[0] = float(seq)
    good = encode(kind, 3, row)
    cut = data.draw(st.integers(0, len(good) - 1))
    flips = data.draw(st.lists(st.tuples(st.integers(0, len(good) - 1), st.integers(1, 255)),
                               min_size=1, max_size=4))
    mutated = bytearray(good)
    for pos, mask in flips:
        mutated[pos] ^= mask
    for bad in (good[:cut], bytes(mutated)):
        if bad == good:
            continue
        with pytest.raises(PacketError):
            decode(bad)
