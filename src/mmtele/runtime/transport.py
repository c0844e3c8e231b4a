"""The two sides' link over Zenoh (the ``live`` extra): explicit endpoints, multicast scouting
off, key expressions under a prefix.

A side opens a :class:`ZenohLink` with the endpoints it listens on and those it connects to,
publishes its frames on ``<prefix>/<name>`` and subscribes to the other side's. Zenoh delivers on
its own threads; each arriving frame is stored with its local arrival time, either in a queue the
caller drains (the relay) or straight into an :class:`Inbox`, the ring a side's compiled tick
reads. Sending can be handed to a thread of the link's own (``put_async``), so a side's loop
spends no time in Zenoh: it queues the frame and goes on.

The GIL orders the two threads of an inbox: Zenoh's thread writes a frame only while it holds the
GIL, and a side's compiled loop, which does not release it, reads only between its sleeps.
"""

from __future__ import annotations

import json
import queue
import threading
import time
from collections import deque
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from mmtele.errors import MmteleError
from mmtele.runtime.wire import MAX_FRAME

INBOX_CAPACITY = 256
"""Frames an inbox holds: a quarter second of commands at 1 kHz."""


class LinkError(MmteleError):
    """The live link cannot be opened (Zenoh missing, an endpoint refused)."""


def zenoh_config(listen: Sequence[str] = (), connect: Sequence[str] = (),
                 scouting: bool = False) -> Any:
    """A Zenoh peer configuration with these endpoints (``tcp/127.0.0.1:7447``, ...)."""
    try:
        import zenoh
    except ImportError:
        raise LinkError("the live runtime needs eclipse-zenoh: pip install 'mmtele[live]'") \
            from None
    cfg = zenoh.Config()
    cfg.insert_json5("mode", json.dumps("peer"))
    cfg.insert_json5("scouting/multicast/enabled", json.dumps(bool(scouting)))
    cfg.insert_json5("listen/endpoints", json.dumps(list(listen)))
    cfg.insert_json5("connect/endpoints", json.dumps(list(connect)))
    return cfg


class Inbox:
    """A ring of frames, written as they arrive and read once per tick. A frame longer than any
    kind is stored cut, with a length that marks it too long (the decoder refuses it)."""

    def __init__(self, capacity: int = INBOX_CAPACITY) -> None:
        self.data = np.zeros((capacity, MAX_FRAME), dtype=np.uint8)
        self.length = np.zeros(capacity, dtype=np.int64)
        self.arrival = np.zeros(capacity)
        self.idx = np.zeros(3, dtype=np.int64)  # written, read, lost to overrun

    def push(self, arrival: float, data: bytes) -> None:
        i = int(self.idx[0]) % self.data.shape[0]
        m = min(len(data), MAX_FRAME)
        self.data[i, :m] = np.frombuffer(data, dtype=np.uint8, count=m)
        self.length[i] = len(data) if len(data) <= MAX_FRAME else MAX_FRAME + 1
        self.arrival[i] = arrival
        self.idx[0] += 1

    @property
    def overrun(self) -> int:
        return int(self.idx[2])


class ZenohLink:
    """Publishers for ``send`` names and queued subscribers for ``receive`` names."""

    def __init__(self, prefix: str, send: Sequence[str], receive: Sequence[str],
                 listen: Sequence[str] = (), connect: Sequence[str] = (),
                 scouting: bool = False, inboxes: Mapping[str, Inbox] | None = None) -> None:
        import zenoh

        try:
            self.session = zenoh.open(zenoh_config(listen, connect, scouting))
        except zenoh.ZError as exc:
            raise LinkError(f"cannot open the Zenoh session (listen {list(listen)}, connect "
                            f"{list(connect)}): {exc}") from None
        self.prefix = prefix.rstrip("/")
        self.pubs = {n: self.session.declare_publisher(f"{self.prefix}/{n}") for n in send}
        self.queues: dict[str, deque[tuple[float, bytes]]] = {n: deque() for n in receive}
        self.inboxes = dict(inboxes or {})
        self.subs = [self.session.declare_subscriber(f"{self.prefix}/{n}", self._sink(n))
                     for n in receive]
        self._outbox: queue.SimpleQueue[tuple[str, bytes] | None] = queue.SimpleQueue()
        self._sender: threading.Thread | None = None

    def _sink(self, name: str) -> Any:
        if name in self.inboxes:
            inbox = self.inboxes[name]

            def into_inbox(sample: Any) -> None:
                inbox.push(time.perf_counter(), sample.payload.to_bytes())
            return into_inbox
        q = self.queues[name]

        def on_sample(sample: Any) -> None:
            q.append((time.perf_counter(), sample.payload.to_bytes()))
        return on_sample

    def put(self, name: str, data: bytes) -> None:
        self.pubs[name].put(data)

    def put_async(self, name: str, data: bytes) -> None:
        """Hand ``data`` to the link's sending thread, which puts it on ``name`` in order."""
        if self._sender is None:
            self._sender = threading.Thread(target=self._send_loop, name="mmtele-send",
                                            daemon=True)
            self._sender.start()
        self._outbox.put((name, data))

    def _send_loop(self) -> None:
        while (item := self._outbox.get()) is not None:
            self.pubs[item[0]].put(item[1])

    def drain(self, name: str) -> list[tuple[float, bytes]]:
        """Every frame that arrived on ``name`` since the last call, with its arrival time."""
        q = self.queues[name]
        out = []
        while q:
            out.append(q.popleft())
        return out

    def close(self) -> None:
        if self._sender is not None:  # what was queued goes out first
            self._outbox.put(None)
            self._sender.join(timeout=1.0)
        for sub in self.subs:
            sub.undeclare()
        for pub in self.pubs.values():
            pub.undeclare()
        self.session.close()
