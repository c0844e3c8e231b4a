"""The link as the simulation uses it: never delivers before its delay, in order when it does
not jitter."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from mmtele.channel import LinkParams, link_draws, link_pop, link_send, link_state


@settings(max_examples=60, deadline=None)
@given(delay=st.integers(0, 300), jitter=st.sampled_from([0.0, 2.0, 20.0]),
       sends=st.lists(st.booleans(), min_size=1, max_size=600))
def test_link_never_delivers_before_its_delay(delay: int, jitter: float,
                                              sends: list[bool]) -> None:
    p = LinkParams(delay=float(delay), vary=0.0, vary_period=0.0, jitter=jitter, loss=0.0,
                   burst_p_gb=0.0, burst_p_bg=0.0, burst_loss=0.0, duplicate=0.0,
                   rate=math.inf, queue_ticks=math.inf)
    line = link_state(len(sends) + 1, 2, link_draws(np.random.default_rng(0), len(sends)))
    delivered: list[tuple[int, int]] = []
    out = np.empty(2)
    horizon = len(sends) + delay + 200
    for k in range(horizon):
        if k < len(sends) and sends[k]:
            assert link_send(k, np.array([float(k), 0.0]), p, line)
        while link_pop(k, line, out):
            delivered.append((int(out[0]), k))
    sent = [k for k, s in enumerate(sends) if s]
    assert sorted(d[0] for d in delivered) == sent  # every one of them
    if jitter == 0.0:
        assert [d[0] for d in delivered] == sent  # in order
        assert all(arrived - sent_at == delay for sent_at, arrived in delivered)
    else:
        assert all(arrived >= sent_at for sent_at, arrived in delivered)


def test_a_full_link_refuses_and_counts() -> None:
    from mmtele.channel.network import LinkStat

    p = LinkParams(10.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, math.inf, math.inf)
    line = link_state(3, 1, link_draws(np.random.default_rng(0), 8))
    assert all(link_send(k, np.array([k]), p, line) for k in range(3))
    assert not link_send(3, np.array([3.0]), p, line)
    assert line.stat[LinkStat.OVERFLOW] == 1
    out = np.empty(1)
    got = []
    while link_pop(12, line, out):
        got.append(out[0])
    assert got == [0.0, 1.0, 2.0]
