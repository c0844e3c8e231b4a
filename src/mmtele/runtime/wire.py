"""The wire format of the packets between the two sides: compact, versioned, checked.

One frame per packet, little-endian::

    offset  size  field
         0     2  magic b"MM"
         2     1  version (WIRE_VERSION)
         3     1  kind: 1 command, 2 parameters, 3 forces (the rows of mmtele.channel.packets)
         4     4  session: a random number the sender draws when it starts
         8     8  sequence number (uint64)
        16     8  sender's timestamp [s] (float64)
        24     2  n, the number of float64 fields that follow
        26  8 n   the packet's fields after SEQ and STAMP, in the layout of its kind
    26 + 8 n  4  CRC-32 of everything before it

A command is 122 bytes, a parameter packet 134, a force packet 94. The same rows the simulation
passes between its blocks go on the wire unchanged, so the live runtime reuses every block.

:func:`decode` raises :class:`WireError` (a :class:`~mmtele.errors.PacketError`) naming why a
frame is unusable: truncated, bad magic, another version, unknown kind, a length that does not fit
the kind, a failed checksum, a non-finite stamp. :class:`Receiver` is what a live side runs on
every frame: it never raises; it decodes, then applies the simulation's receiver rules (newest
only, not older than ``max_age``), rejects a replayed frame (an old session, or a sequence number
already seen), and counts every rejection by reason. A sender that restarts draws a new session and
starts its sequence again; its first frame is accepted when its stamp is newer than the last
accepted one, so a restarted robot side is taken back at once and an old capture replayed later is
not.
"""

from __future__ import annotations

import math
import struct
import zlib
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from mmtele.channel.packets import CommandPacket, ForcePacket, ParamPacket
from mmtele.errors import PacketError

WIRE_VERSION = 1
MAGIC = b"MM"
KIND_COMMAND = 1
KIND_PARAMS = 2
KIND_FORCES = 3
FIELDS = {KIND_COMMAND: int(CommandPacket.N_FIELDS), KIND_PARAMS: int(ParamPacket.N_FIELDS),
          KIND_FORCES: int(ForcePacket.N_FIELDS)}
"""Fields of each kind's row, SEQ and STAMP included."""
_HEAD = struct.Struct("<2sBBIQdH")
_CRC = struct.Struct("<I")
HEADER_SIZE = _HEAD.size


class WireError(PacketError):
    """A frame that cannot be used; ``reason`` names why (the receiver counts by it)."""

    def __init__(self, reason: str, detail: str) -> None:
        super().__init__(f"{reason}: {detail}")
        self.reason = reason


def frame_size(kind: int) -> int:
    """Bytes of a frame of ``kind``."""
    return HEADER_SIZE + 8 * (FIELDS[kind] - 2) + _CRC.size


def encode(kind: int, session: int, row: NDArray[np.float64]) -> bytes:
    """A frame of ``kind`` from a packet row (its SEQ and STAMP first, as in the simulation)."""
    if kind not in FIELDS:
        raise ValueError(f"unknown packet kind {kind}")
    n = FIELDS[kind]
    if row.shape[0] < n:
        raise ValueError(f"a kind {kind} row has {n} fields, got {row.shape[0]}")
    seq = int(row[0])
    head = _HEAD.pack(MAGIC, WIRE_VERSION, kind, session & 0xFFFFFFFF, seq, float(row[1]), n - 2)
    body = head + np.ascontiguousarray(row[2:n], dtype="<f8").tobytes()
    return body + _CRC.pack(zlib.crc32(body))


@dataclass(frozen=True)
class Frame:
    kind: int
    session: int
    seq: int
    stamp: float
    row: NDArray[np.float64]  # the packet row, SEQ and STAMP first


def decode(data: bytes) -> Frame:
    """The frame in ``data``, or :class:`WireError`."""
    if len(data) < HEADER_SIZE + _CRC.size:
        raise WireError("truncated", f"{len(data)} bytes, a frame has at least "
                        f"{HEADER_SIZE + _CRC.size}")
    magic, version, kind, session, seq, stamp, n = _HEAD.unpack_from(data)
    if magic != MAGIC:
        raise WireError("magic", f"starts with {magic!r}, not {MAGIC!r}")
    if version != WIRE_VERSION:
        raise WireError("version", f"version {version}, this side speaks {WIRE_VERSION}")
    if kind not in FIELDS:
        raise WireError("kind", f"unknown kind {kind}")
    if n != FIELDS[kind] - 2:
        raise WireError("length", f"kind {kind} carries {FIELDS[kind] - 2} fields, not {n}")
    size = frame_size(kind)
    if len(data) != size:
        raise WireError("truncated" if len(data) < size else "length",
                        f"{len(data)} bytes, a kind {kind} frame has {size}")
    (crc,) = _CRC.unpack_from(data, size - _CRC.size)
    if crc != zlib.crc32(data[:size - _CRC.size]):
        raise WireError("checksum", "CRC-32 does not match: the frame is corrupt")
    if not math.isfinite(stamp):
        raise WireError("stamp", f"timestamp {stamp}")
    row = np.empty(FIELDS[kind])
    row[0] = float(seq)
    row[1] = stamp
    row[2:] = np.frombuffer(data, "<f8", count=n, offset=HEADER_SIZE)
    return Frame(kind, session, seq, stamp, row)


REASONS = ("truncated", "magic", "version", "kind", "length", "checksum", "stamp", "wrong_kind",
           "replayed", "duplicate", "out_of_order", "late")


@dataclass
class Receiver:
    """One side's receiver for one kind of frame: decode, check, keep the newest; count."""

    kind: int
    max_age: float = 5.0  # [s]
    session: int | None = None
    last_seq: int = -1
    last_stamp: float = -math.inf
    accepted: int = 0
    rejected: dict[str, int] = field(default_factory=lambda: dict.fromkeys(REASONS, 0))

    def accept(self, data: bytes, now: float) -> Frame | None:
        """The frame if it is good and newer than any before, else None (and counted)."""
        try:
            f = decode(data)
        except WireError as exc:
            self.rejected[exc.reason] += 1
            return None
        reason = self._rule(f, now)
        if reason is not None:
            self.rejected[reason] += 1
            return None
        self.session, self.last_seq, self.last_stamp = f.session, f.seq, f.stamp
        self.accepted += 1
        return f

    def _rule(self, f: Frame, now: float) -> str | None:
        if f.kind != self.kind:
            return "wrong_kind"
        if now - f.stamp > self.max_age:
            return "late"
        if f.session != self.session:  # a new sender, or an old capture replayed
            return None if f.stamp > self.last_stamp else "replayed"
        if f.seq == self.last_seq:
            return "duplicate"
        if f.seq < self.last_seq:
            return "out_of_order"
        return None
