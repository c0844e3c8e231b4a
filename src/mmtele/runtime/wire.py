"""The wire format of the packets between the two sides: compact, versioned, checked.

One frame per packet, little-endian::

    offset  size  field
         0     2  magic b"MM"
         2     1  version (WIRE_VERSION)
         3     1  kind: 1 command, 2 parameters, 3 forces (the rows of mmtele.channel.packets)
         4     8  session: the number the two sides' handshake agreed (mmtele.runtime.handshake)
        12     8  sequence number (uint64)
        20     8  sender's timestamp [s] (float64)
        28     2  n, the number of float64 fields that follow
        30  8 n   the packet's fields after SEQ and STAMP, in the layout of its kind
    30 + 8 n  4  CRC-32 of everything before it

A command is 130 bytes, a parameter packet 146, a force packet 98. On the link every frame is
followed by its 16-byte authentication tag (:mod:`mmtele.runtime.auth`), which the link checks and
strips before a frame reaches this codec. Version 3 widened the session to 64 bits; version 2
added the parameter packet's contact model. A frame of another version is refused as
``version``.
The same rows the simulation passes between its blocks go on the wire unchanged, so the live
runtime reuses every block.

:func:`decode` raises :class:`WireError` (a :class:`~mmtele.errors.PacketError`) naming why a
frame is unusable: truncated, bad magic, another version, unknown kind, a length that does not fit
the kind, a failed checksum, a non-finite stamp. :class:`Receiver` is what a live side runs on
every frame: it never raises; it decodes, then applies the simulation's receiver rules (the
session the handshake agreed, not older than ``max_age`` nor from the future, every field in its
box, newest only: :mod:`mmtele.channel.receiver`'s one rule, which the simulated channel applies
too), and counts every rejection by reason.

The codec and the receiver's rules are compiled (numba), one implementation for both callers: the
Python functions here for tests, tools and the relay, and the live sides' compiled loops, which
decode, check and encode frames without leaving compiled code. The CRC-32 is written by hand
(the table-driven IEEE 802.3 polynomial, equal to ``zlib.crc32``) because compiled code cannot
call zlib; over a frame's 146 bytes it takes about 0.2 us. It guards against corruption only;
authenticity is the tag's.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit
from numpy.typing import NDArray

from mmtele.channel.checks import FieldBox
from mmtele.channel.packets import (
    KIND_COMMAND,
    KIND_FORCES,
    KIND_PARAMS,
    CommandPacket,
    ForcePacket,
    ParamPacket,
)
from mmtele.channel.receiver import (
    R_CHECKSUM,
    R_KIND,
    R_LENGTH,
    R_MAGIC,
    R_STAMP,
    R_TRUNCATED,
    R_VERSION,
    REASONS,
    RX_ACCEPTED,
    RX_COUNTS,
    RX_HAVE,
    RX_KIND,
    RX_LAST_STAMP,
    U_SEQ,
    U_SESSION,
    rx_rule,
    rx_state,
)
from mmtele.errors import PacketError

__all__ = ["KIND_COMMAND", "KIND_FORCES", "KIND_PARAMS", "REASONS", "RX_ACCEPTED"]

WIRE_VERSION = 4
MAGIC = b"MM"
FIELDS = {KIND_COMMAND: int(CommandPacket.N_FIELDS), KIND_PARAMS: int(ParamPacket.N_FIELDS),
          KIND_FORCES: int(ForcePacket.N_FIELDS)}
"""Fields of each kind's row, SEQ and STAMP included."""
HEADER_SIZE = 30
CRC_SIZE = 4
MAX_FIELDS = max(FIELDS.values())
MAX_FRAME = HEADER_SIZE + 8 * (MAX_FIELDS - 2) + CRC_SIZE
_FIELDS_OF = np.zeros(256, dtype=np.int64)  # by kind; 0: no such kind
for _k, _n in FIELDS.items():
    _FIELDS_OF[_k] = _n
_MAGIC0, _MAGIC1 = MAGIC[0], MAGIC[1]

_DETAIL = {R_TRUNCATED: "shorter than a frame of its kind",
           R_MAGIC: f"does not start with {MAGIC!r}",
           R_VERSION: f"not version {WIRE_VERSION}, which this side speaks",
           R_KIND: "an unknown kind", R_LENGTH: "a length that does not fit its kind",
           R_CHECKSUM: "CRC-32 does not match: the frame is corrupt",
           R_STAMP: "a timestamp that is not finite"}


def _crc_table() -> NDArray[np.int64]:
    t = np.zeros(256, dtype=np.int64)
    for i in range(256):
        c = i
        for _ in range(8):
            c = (c >> 1) ^ 0xEDB88320 if c & 1 else c >> 1
        t[i] = c
    return t


_CRC_TABLE = _crc_table()


@njit(cache=True)
def crc32(buf: NDArray[np.uint8], n: int) -> int:
    """CRC-32 (IEEE 802.3, as ``zlib.crc32``) of ``buf[:n]``."""
    c = 0xFFFFFFFF
    for i in range(n):
        c = _CRC_TABLE[(c ^ buf[i]) & 0xFF] ^ (c >> 8)
    return c ^ 0xFFFFFFFF


@njit(cache=True)
def frame_bytes(kind: int) -> int:
    """Bytes of a frame of ``kind`` (0 for an unknown kind)."""
    n = _FIELDS_OF[kind] if 0 <= kind < 256 else 0
    return HEADER_SIZE + 8 * (n - 2) + CRC_SIZE if n > 0 else 0


@njit(cache=True)
def _put_uint(out: NDArray[np.uint8], at: int, v: np.uint64, size: int) -> None:
    for j in range(size):
        out[at + j] = np.uint8((v >> np.uint64(8 * j)) & np.uint64(0xFF))


@njit(cache=True)
def _get_uint(buf: NDArray[np.uint8], at: int, size: int) -> np.uint64:
    v = np.uint64(0)
    for j in range(size):
        v |= np.uint64(buf[at + j]) << np.uint64(8 * j)
    return v


@njit(cache=True)
def encode_into(kind: int, session: int, row: NDArray[np.float64], out: NDArray[np.uint8]) -> int:
    """Write the frame of ``kind`` for the packet ``row`` (its SEQ and STAMP first) into ``out``;
    returns its length in bytes (0: an unknown kind, a short row or a short buffer)."""
    size = frame_bytes(kind)
    n = _FIELDS_OF[kind] if 0 <= kind < 256 else 0
    if size == 0 or row.shape[0] < n or out.shape[0] < size:
        return 0
    out[0] = _MAGIC0
    out[1] = _MAGIC1
    out[2] = WIRE_VERSION
    out[3] = kind
    _put_uint(out, 4, np.uint64(session), 8)
    _put_uint(out, 12, np.uint64(row[0]), 8)
    rb = row.view(np.uint8)
    for j in range(8):
        out[20 + j] = rb[8 + j]
    _put_uint(out, 28, np.uint64(n - 2), 2)
    for j in range(8 * (n - 2)):
        out[HEADER_SIZE + j] = rb[16 + j]
    _put_uint(out, size - CRC_SIZE, np.uint64(crc32(out, size - CRC_SIZE)), 4)
    return size


@njit(cache=True)
def decode_into(buf: NDArray[np.uint8], n_bytes: int, row: NDArray[np.float64],
                head: NDArray[np.uint64]) -> int:
    """Check the frame in ``buf[:n_bytes]``; if good, its packet row goes to ``row`` (SEQ and
    STAMP first; ``row`` has room for the largest kind) and kind, session, sequence number to
    ``head``. Returns 0, or the reason code of why it is unusable."""
    if n_bytes < HEADER_SIZE + CRC_SIZE:
        return R_TRUNCATED
    if buf[0] != _MAGIC0 or buf[1] != _MAGIC1:
        return R_MAGIC
    if buf[2] != WIRE_VERSION:
        return R_VERSION
    kind = int(buf[3])
    size = frame_bytes(kind)
    if size == 0:
        return R_KIND
    n = _FIELDS_OF[kind]
    if int(_get_uint(buf, 28, 2)) != n - 2:
        return R_LENGTH
    if n_bytes != size:
        return R_TRUNCATED if n_bytes < size else R_LENGTH
    if int(_get_uint(buf, size - CRC_SIZE, 4)) != crc32(buf, size - CRC_SIZE):
        return R_CHECKSUM
    rb = row.view(np.uint8)
    for j in range(8):
        rb[8 + j] = buf[20 + j]
    if not np.isfinite(row[1]):
        return R_STAMP
    for j in range(8 * (n - 2)):
        rb[16 + j] = buf[HEADER_SIZE + j]
    seq = _get_uint(buf, 12, 8)
    row[0] = float(seq)
    head[0] = np.uint64(kind)
    head[1] = _get_uint(buf, 4, 8)
    head[2] = seq
    return 0


@njit(cache=True)
def rx_accept(rx_i: NDArray[np.int64], rx_seq: NDArray[np.uint64], rx_f: NDArray[np.float64],
              box: FieldBox, buf: NDArray[np.uint8], n_bytes: int, now: float,
              row: NDArray[np.float64], head: NDArray[np.uint64]) -> int:
    """A receiver on one frame at local wall time ``now`` [s]: decode and check the bytes, then
    the receiver's rule (:func:`mmtele.channel.receiver.rx_rule`). Returns 0 and the frame in
    ``row`` if taken, else the reason code, counted in ``rx_i``."""
    r = decode_into(buf, n_bytes, row, head)
    if r != 0:
        rx_i[RX_COUNTS + r - 1] += 1
        return r
    kind = int(head[0])
    return rx_rule(rx_i, rx_seq, rx_f, box.lo, box.hi, box.nan_ok, box.speed, kind, head[1],
                   row, _FIELDS_OF[kind], now)


class WireError(PacketError):
    """A frame that cannot be used; ``reason`` names why (the receiver counts by it)."""

    def __init__(self, reason: str, detail: str) -> None:
        super().__init__(f"{reason}: {detail}")
        self.reason = reason


def frame_size(kind: int) -> int:
    """Bytes of a frame of ``kind``."""
    return HEADER_SIZE + 8 * (FIELDS[kind] - 2) + CRC_SIZE


def encode(kind: int, session: int, row: NDArray[np.float64]) -> bytes:
    """A frame of ``kind`` from a packet row (its SEQ and STAMP first, as in the simulation)."""
    if kind not in FIELDS:
        raise ValueError(f"unknown packet kind {kind}")
    n = FIELDS[kind]
    if row.shape[0] < n:
        raise ValueError(f"a kind {kind} row has {n} fields, got {row.shape[0]}")
    out = np.empty(MAX_FRAME, dtype=np.uint8)
    size = encode_into(kind, np.uint64(session),  # type: ignore[arg-type]
                       np.ascontiguousarray(row, dtype=np.float64), out)
    return out[:size].tobytes()


@dataclass(frozen=True)
class Frame:
    kind: int
    session: int
    seq: int
    stamp: float
    row: NDArray[np.float64]  # the packet row, SEQ and STAMP first


def _as_buffer(data: bytes) -> NDArray[np.uint8]:
    buf = np.zeros(max(len(data), 1), dtype=np.uint8)
    buf[:len(data)] = np.frombuffer(data, dtype=np.uint8)
    return buf


def _frame(row: NDArray[np.float64], head: NDArray[np.uint64]) -> Frame:
    kind = int(head[0])
    return Frame(kind, int(head[1]), int(head[2]), float(row[1]), row[:FIELDS[kind]].copy())


def decode(data: bytes) -> Frame:
    """The frame in ``data``, or :class:`WireError`."""
    row = np.empty(MAX_FIELDS)
    head = np.zeros(3, dtype=np.uint64)
    r = decode_into(_as_buffer(data), len(data), row, head)
    if r != 0:
        raise WireError(REASONS[r - 1], f"{len(data)} bytes: {_DETAIL[r]}")
    return _frame(row, head)


class Receiver:
    """One side's receiver for one kind of frame: decode, check, keep the newest; count. The
    state is in three small arrays, so a compiled loop runs the same rules on it."""

    def __init__(self, kind: int, max_age: float = 5.0, box: FieldBox | None = None,
                 future: float = math.inf) -> None:
        self.state = rx_state(kind, max_age, box, future)
        self.rx_i, self.rx_seq, self.rx_f, self.box = self.state
        self._row = np.empty(MAX_FIELDS)
        self._head = np.zeros(3, dtype=np.uint64)

    @property
    def kind(self) -> int:
        return int(self.rx_i[RX_KIND])

    @property
    def accepted(self) -> int:
        return int(self.rx_i[RX_ACCEPTED])

    @property
    def rejected(self) -> dict[str, int]:
        return {r: int(self.rx_i[RX_COUNTS + i]) for i, r in enumerate(REASONS)}

    @property
    def session(self) -> int | None:
        """The session of the last frame taken (None: none yet)."""
        return int(self.rx_seq[U_SESSION]) if self.rx_i[RX_HAVE] == 1 else None

    @property
    def last_seq(self) -> int:
        return int(self.rx_seq[U_SEQ]) if self.session is not None else -1

    @property
    def last_stamp(self) -> float:
        return float(self.rx_f[RX_LAST_STAMP])

    def accept(self, data: bytes, now: float) -> Frame | None:
        """The frame if it is good and newer than any before, else None (and counted)."""
        r = rx_accept(self.rx_i, self.rx_seq, self.rx_f, self.box, _as_buffer(data), len(data),
                      now, self._row, self._head)
        return _frame(self._row, self._head) if r == 0 else None
