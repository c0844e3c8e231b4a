"""The two sides' link over Zenoh (the ``live`` extra): explicit endpoints, multicast scouting
off, key expressions under a prefix.

A side opens a :class:`ZenohLink` with the endpoints it listens on and those it connects to,
publishes its frames on ``<prefix>/<name>`` and subscribes to the other side's. Zenoh delivers on
its own threads; each arriving frame is queued with its local arrival time and the side's loop
drains the queue once per tick, so nothing of the loop runs on Zenoh's threads.
"""

from __future__ import annotations

import json
import time
from collections import deque
from collections.abc import Sequence
from typing import Any

from mmtele.errors import MmteleError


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


class ZenohLink:
    """Publishers for ``send`` names and queued subscribers for ``receive`` names."""

    def __init__(self, prefix: str, send: Sequence[str], receive: Sequence[str],
                 listen: Sequence[str] = (), connect: Sequence[str] = (),
                 scouting: bool = False) -> None:
        import zenoh

        try:
            self.session = zenoh.open(zenoh_config(listen, connect, scouting))
        except zenoh.ZError as exc:
            raise LinkError(f"cannot open the Zenoh session (listen {list(listen)}, connect "
                            f"{list(connect)}): {exc}") from None
        self.prefix = prefix.rstrip("/")
        self.pubs = {n: self.session.declare_publisher(f"{self.prefix}/{n}") for n in send}
        self.queues: dict[str, deque[tuple[float, bytes]]] = {n: deque() for n in receive}
        self.subs = [self.session.declare_subscriber(f"{self.prefix}/{n}", self._sink(n))
                     for n in receive]

    def _sink(self, name: str) -> Any:
        queue = self.queues[name]

        def on_sample(sample: Any) -> None:
            queue.append((time.perf_counter(), sample.payload.to_bytes()))
        return on_sample

    def put(self, name: str, data: bytes) -> None:
        self.pubs[name].put(data)

    def drain(self, name: str) -> list[tuple[float, bytes]]:
        """Every frame that arrived on ``name`` since the last call, with its arrival time."""
        q = self.queues[name]
        out = []
        while q:
            out.append(q.popleft())
        return out

    def close(self) -> None:
        for sub in self.subs:
            sub.undeclare()
        for pub in self.pubs.values():
            pub.undeclare()
        self.session.close()
