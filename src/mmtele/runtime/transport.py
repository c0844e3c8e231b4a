"""The two sides' link over Zenoh (the ``live`` extra): explicit endpoints, multicast scouting
off, key expressions under a prefix.

A side opens a :class:`ZenohLink` with the endpoints it listens on and those it connects to,
publishes its frames on ``<prefix>/<name>`` and subscribes to the other side's. Zenoh delivers on
its own threads; each arriving frame is stored with its local arrival time, either in a queue the
caller drains (the relay) or straight into an :class:`Inbox`, the ring a side's compiled tick
reads. A side's compiled loop sends through an :class:`Outbox`: it writes the frame into a ring
and wakes the link's sending thread through an eventfd, so the loop spends no time in Zenoh and
never waits on the network.

Each ring has one writer and one reader on different threads, and the compiled loop runs without
the GIL: a writer fills a slot, then publishes it by raising the ring's count (a release store
from compiled code; from Python the count is raised after the slot's stores, which x86-64 and
ARMv8 keep in order for a reader that loads the count with acquire ordering, as the compiled
reader does). A frame overwritten while it is read (a writer a whole ring ahead) fails its
CRC-32 and is refused.
"""

from __future__ import annotations

import json
import os
import threading
import time
import weakref
from collections import deque
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from mmtele.errors import MmteleError
from mmtele.runtime.wire import MAX_FRAME

INBOX_CAPACITY = 256
"""Frames an inbox holds: a quarter second of commands at 1 kHz."""
OUTBOX_CAPACITY = 64


class LinkError(MmteleError):
    """The live link cannot be opened (Zenoh missing, an endpoint refused)."""


@dataclass(frozen=True)
class TlsFiles:
    """Zenoh's TLS for ``tls/`` endpoints: the certificate authority both sides trust, and this
    process's certificate and private key (PEM files). With ``mutual`` a listener asks every
    peer for a certificate the authority signed (mutual TLS), and a connecting process shows its
    own."""

    ca: Path
    cert: Path | None = None
    key: Path | None = None
    mutual: bool = False

    def check(self) -> None:
        for name, f in (("--tls-ca", self.ca), ("--tls-cert", self.cert),
                        ("--tls-key", self.key)):
            if f is not None and not f.is_file():
                raise LinkError(f"{name} {str(f)!r}: no such file")
        if (self.cert is None) != (self.key is None):
            raise LinkError("--tls-cert and --tls-key go together")
        if self.mutual and self.cert is None:
            raise LinkError("--mtls needs this process's --tls-cert and --tls-key")


LOWLATENCY = True
"""The transport every mmtele process uses by default: Zenoh's low-latency unicast transport,
with QoS off (which that transport requires). It sends each message at once, with no batching,
no priority queues and no fragmentation: a message must fit one transport batch (64 kB; an
mmtele frame is under 200 bytes), and a link's messages share one queue, which mmtele's traffic
(one stream of small frames each way) does not notice. Every peer of one deployment must use the
same transport: a peer on Zenoh's default one cannot open a session with it (``--zenoh-transport
default`` on every process, for a peer that needs it)."""


def zenoh_config(listen: Sequence[str] = (), connect: Sequence[str] = (),
                 scouting: bool = False, tls: TlsFiles | None = None,
                 lowlatency: bool = LOWLATENCY) -> Any:
    """A Zenoh peer configuration with these endpoints (``tcp/127.0.0.1:7447``,
    ``tls/robot-pc:7447``, ...), multicast scouting off unless asked, TLS if given, and the
    low-latency transport unless told otherwise (:data:`LOWLATENCY`)."""
    try:
        import zenoh
    except ImportError:
        raise LinkError("the live runtime needs eclipse-zenoh: pip install 'mmtele[live]'") \
            from None
    cfg = zenoh.Config()
    cfg.insert_json5("mode", json.dumps("peer"))
    cfg.insert_json5("scouting/multicast/enabled", json.dumps(bool(scouting)))
    cfg.insert_json5("scouting/gossip/enabled", json.dumps(False))
    cfg.insert_json5("listen/endpoints", json.dumps(list(listen)))
    cfg.insert_json5("connect/endpoints", json.dumps(list(connect)))
    # a peer not yet listening (or lost) is tried again within half a second, not after
    # Zenoh's backoff to 4 s: a side that starts before its relay would otherwise miss seconds
    cfg.insert_json5("connect/retry", json.dumps({"period_init_ms": 100, "period_max_ms": 500,
                                                  "period_increase_factor": 2}))
    if lowlatency:
        cfg.insert_json5("transport/unicast/lowlatency", "true")
        cfg.insert_json5("transport/unicast/qos/enabled", "false")
    if tls is not None:
        tls.check()
        t: dict[str, Any] = {"root_ca_certificate": str(tls.ca),
                             "enable_mtls": bool(tls.mutual)}
        if tls.cert is not None and tls.key is not None:
            t.update(listen_certificate=str(tls.cert), listen_private_key=str(tls.key),
                     connect_certificate=str(tls.cert), connect_private_key=str(tls.key))
        cfg.insert_json5("transport/link/tls", json.dumps(t))
    return cfg


class Inbox:
    """A ring of frames, written as they arrive and read once per tick. A frame longer than any
    kind is stored cut, with a length that marks it too long (the decoder refuses it).

    :meth:`push` runs on the link's thread for every frame, with memory the thread last touched
    a millisecond ago: it writes through memoryviews of the arrays and keeps its own count as a
    Python integer, so that a frame costs a slice copy and three stores, not a dozen numpy
    calls (0.39 against 2.2 us a frame, measured hot)."""

    def __init__(self, capacity: int = INBOX_CAPACITY) -> None:
        self.data = np.zeros((capacity, MAX_FRAME), dtype=np.uint8)
        self.length = np.zeros(capacity, dtype=np.int64)
        self.arrival = np.zeros(capacity)
        self.idx = np.zeros(3, dtype=np.int64)  # written, read, lost to overrun
        self._flat = self.data.data.cast("B")
        self._length = self.length.data.cast("B").cast("q")
        self._arrival = self.arrival.data.cast("B").cast("d")
        self._idx = self.idx.data.cast("B").cast("q")
        self._written = 0

    def push(self, arrival: float, data: bytes) -> None:
        w = self._written
        i = w % len(self._length)
        n = len(data)
        at = i * MAX_FRAME
        if n <= MAX_FRAME:
            self._flat[at:at + n] = data
            self._length[i] = n
        else:
            self._flat[at:at + MAX_FRAME] = data[:MAX_FRAME]
            self._length[i] = MAX_FRAME + 1
        self._arrival[i] = arrival
        self._written = w + 1
        self._idx[0] = w + 1  # one aligned 8-byte store, after the slot's: the frame is out

    @property
    def overrun(self) -> int:
        return int(self.idx[2])


class Outbox:
    """A ring of frames a side's compiled loop writes; :class:`OutboxSender` sends them.
    :meth:`take` reads it through memoryviews, as :meth:`Inbox.push` writes its ring."""

    def __init__(self, capacity: int = OUTBOX_CAPACITY) -> None:
        self.data = np.zeros((capacity, MAX_FRAME), dtype=np.uint8)
        self.length = np.zeros(capacity, dtype=np.int64)
        self.idx = np.zeros(3, dtype=np.int64)  # written, taken by the sender, lost to overrun
        self.fd = os.eventfd(0, os.EFD_CLOEXEC)
        self.one = np.ones(1, dtype=np.uint64)
        self._flat = self.data.data.cast("B")
        self._length = self.length.data.cast("B").cast("q")
        self._idx = self.idx.data.cast("B").cast("q")
        self._closer = weakref.finalize(self, os.close, self.fd)

    def take(self) -> list[bytes]:
        """The frames written since the last call, oldest first."""
        idx, length, flat = self._idx, self._length, self._flat
        cap = len(length)
        written = idx[0]  # the writer raises it after the slot's stores
        first = idx[1]
        if written - first > cap:
            idx[2] += written - first - cap
            first = written - cap
        out = []
        for f in range(first, written):
            at = (f % cap) * MAX_FRAME
            out.append(bytes(flat[at:at + length[f % cap]]))
        idx[1] = written
        return out

    def close(self) -> None:
        self._closer()


class OutboxSender:
    """A thread that sleeps on an outbox's eventfd and hands each frame to ``send``.

    It is the only caller of ``send`` for its outbox, so a send that blocks blocks this thread
    alone: the low-latency transport writes to the socket in the caller's thread, and when a
    peer stops reading (a stalled process, a link whose packets go nowhere) that write waits
    once the socket's buffer is full, until Zenoh's lease ends the session (``docs/runtime.md``).
    The loop meanwhile keeps its clock; what it writes meanwhile overruns the ring and is
    counted, and the longest send is kept (:meth:`summary`)."""

    def __init__(self, outbox: Outbox, send: Any) -> None:
        self.outbox, self.send = outbox, send
        self.sent = 0
        self.longest_s = 0.0  # the longest single send [s]
        self._stop = False
        self.thread = threading.Thread(target=self._run, name="mmtele-send", daemon=True)
        self.thread.start()

    def _run(self) -> None:
        clock = time.perf_counter
        while True:
            os.eventfd_read(self.outbox.fd)  # blocks without the GIL until frames are written
            for data in self.outbox.take():
                t = clock()
                self.send(data)
                took = clock() - t
                if took > self.longest_s:
                    self.longest_s = took
                self.sent += 1
            if self._stop:
                return

    def close(self) -> None:
        """Send what is written, then stop."""
        self._stop = True
        os.eventfd_write(self.outbox.fd, 1)
        self.thread.join(timeout=2.0)

    def summary(self) -> dict[str, Any]:
        """Frames sent, frames the loop wrote that were overwritten before this thread took
        them, and the longest single send [s]."""
        return {"frames_sent": self.sent, "frames_lost_unsent": int(self.outbox.idx[2]),
                "longest_send_s": self.longest_s}


class ZenohLink:
    """Publishers for ``send`` names and subscribers for ``receive`` names: each arriving frame
    goes, with its local arrival time, to the name's sink if one is given (a side's guard,
    :mod:`mmtele.runtime.handshake`, or an inbox's ``push``), else into a queue."""

    def __init__(self, prefix: str, send: Sequence[str], receive: Sequence[str],
                 listen: Sequence[str] = (), connect: Sequence[str] = (),
                 scouting: bool = False,
                 sinks: Mapping[str, Callable[[float, bytes], None]] | None = None,
                 tls: TlsFiles | None = None, lowlatency: bool = LOWLATENCY) -> None:
        import zenoh

        try:
            self.session = zenoh.open(zenoh_config(listen, connect, scouting, tls, lowlatency))
        except zenoh.ZError as exc:
            raise LinkError(f"cannot open the Zenoh session (listen {list(listen)}, connect "
                            f"{list(connect)}): {exc}") from None
        self.prefix = prefix.rstrip("/")
        self.pubs = {n: self.session.declare_publisher(f"{self.prefix}/{n}") for n in send}
        self.queues: dict[str, deque[tuple[float, bytes]]] = {n: deque() for n in receive}
        self.sinks = dict(sinks or {})
        self.subs = [self.session.declare_subscriber(f"{self.prefix}/{n}", self._sink(n))
                     for n in receive]
        self.senders: list[OutboxSender] = []

    def _sink(self, name: str) -> Any:
        if name in self.sinks:
            sink = self.sinks[name]

            def into_sink(sample: Any) -> None:
                sink(time.perf_counter(), sample.payload.to_bytes())
            return into_sink
        q = self.queues[name]

        def on_sample(sample: Any) -> None:
            q.append((time.perf_counter(), sample.payload.to_bytes()))
        return on_sample

    def put(self, name: str, data: bytes) -> None:
        self.pubs[name].put(data)

    def attach(self, name: str, outbox: Outbox,
               send: Callable[[bytes], None] | None = None) -> None:
        """Send every frame written into ``outbox`` on ``name``, from a thread of its own;
        through ``send`` if given (a guard that tags it and puts it here)."""
        self.senders.append(OutboxSender(outbox, send or self.pubs[name].put))

    def summary(self) -> dict[str, Any]:
        """Each sending thread's :meth:`OutboxSender.summary` (one per attached outbox)."""
        return {"senders": [sender.summary() for sender in self.senders]}

    def drain(self, name: str) -> list[tuple[float, bytes]]:
        """Every frame that arrived on ``name`` since the last call, with its arrival time."""
        q = self.queues[name]
        out = []
        while q:
            out.append(q.popleft())
        return out

    def close(self) -> None:
        for sender in self.senders:  # what was written goes out first
            sender.close()
        for sub in self.subs:
            sub.undeclare()
        for pub in self.pubs.values():
            pub.undeclare()
        self.session.close()
