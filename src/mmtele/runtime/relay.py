"""A delay and loss emulator on the live link: the channel model of :mod:`mmtele.channel.network`
applied to real traffic, without root and without kernel netem.

The relay is a Zenoh peer between the two sides. The operator side publishes under
``<prefix>/op``, the robot side under ``<prefix>/robot``; the relay forwards ``op/cmd`` to
``robot/cmd`` and ``robot/params`` to ``op/params``, each direction through its own
:class:`~mmtele.channel.network.LinkState` stepped at 1 kHz by a :class:`TickClock`. The frames'
bytes are kept aside and the link model queues their index, so every decision (loss, bursts,
delay, jitter, duplication, the bandwidth cap) is the simulation's own code, with seeded draws.
"""

from __future__ import annotations

from collections import deque
from typing import Any

import numpy as np

from mmtele.channel.network import LinkParams, link_draws, link_pop, link_send, link_state
from mmtele.runtime.clock import TickClock


class RelayDirection:
    """One direction: frames in, the link model, frames out when due."""

    def __init__(self, params: LinkParams, capacity: int, rng: np.random.Generator) -> None:
        self.p = params
        self.state = link_state(capacity, 1, link_draws(rng, 1 << 16))
        self.frames: dict[int, bytes] = {}
        self.sent: deque[tuple[int, int]] = deque()
        self.next_id = 0
        self.row = np.zeros(1)
        self.out = np.zeros(1)
        self.keep = int(params.delay + params.vary + 6 * params.jitter + params.queue_ticks) + 50
        self.forwarded = 0

    def push(self, k: int, data: bytes) -> None:
        i = self.next_id
        self.next_id += 1
        self.frames[i] = data
        self.sent.append((k, i))
        self.row[0] = i
        link_send(k, self.row, self.p, self.state)

    def due(self, k: int) -> list[bytes]:
        out = []
        while link_pop(k, self.state, self.out):
            data = self.frames.get(int(self.out[0]))
            if data is not None:
                out.append(data)
        while self.sent and self.sent[0][0] < k - self.keep:  # past any delay: forget
            self.frames.pop(self.sent.popleft()[1], None)
        self.forwarded += len(out)
        return out


def run_relay(link: Any, forward: LinkParams, backward: LinkParams, n_ticks: int,
              seed: int = 0, stop: Any = None, tagger: Any = None) -> dict[str, Any]:
    """Relay ``n_ticks`` at 1 kHz over ``link`` (a ZenohLink with send ``robot/cmd``,
    ``op/params`` and receive ``op/cmd``, ``robot/params``); returns what it did. With a
    ``tagger`` (:class:`~mmtele.runtime.auth.Tagger` of the deployment's key) a frame whose tag
    fails is dropped on arrival and counted, so the relay forwards only what a key holder sent."""
    rng = np.random.default_rng([seed, 7])
    cap = 4096
    fwd = RelayDirection(forward, cap, rng)
    bwd = RelayDirection(backward, cap, rng)
    clock = TickClock(1e-3, n_ticks)
    refused = {"forward": 0, "backward": 0}
    clock.start()
    for k in range(n_ticks):
        clock.wait()
        clock.begin()
        for _, data in link.drain("op/cmd"):
            if tagger is None or tagger.open(data) is not None:
                fwd.push(k, data)
            else:
                refused["forward"] += 1
        for _, data in link.drain("robot/params"):
            if tagger is None or tagger.open(data) is not None:
                bwd.push(k, data)
            else:
                refused["backward"] += 1
        for data in fwd.due(k):
            link.put("robot/cmd", data)
        for data in bwd.due(k):
            link.put("op/params", data)
        clock.end()
        if stop is not None and stop():
            break
    from mmtele.channel.network import LinkStat

    def counts(d: RelayDirection) -> dict[str, int]:
        st = d.state.stat
        return {"received": int(st[LinkStat.SENT]), "lost": int(st[LinkStat.LOST]),
                "duplicated": int(st[LinkStat.DUPLICATED]), "forwarded": d.forwarded}

    return {"forward": {**counts(fwd), "refused_unauthentic": refused["forward"]},
            "backward": {**counts(bwd), "refused_unauthentic": refused["backward"]},
            "keyed": tagger is not None, "clock": clock.stats()}
