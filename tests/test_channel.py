"""The constant-delay channel: delivery never before the delay, in order, counted overflow."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from mmtele.channel import DelayLine


@settings(max_examples=60, deadline=None)
@given(delay=st.integers(0, 300), sends=st.lists(st.booleans(), min_size=1, max_size=600))
def test_channel_never_delivers_before_its_delay(delay: int, sends: list[bool]) -> None:
    line = DelayLine(delay, n_fields=2, capacity=len(sends) + 1)
    delivered: list[tuple[int, int]] = []
    for k, send in enumerate(sends):
        if send:
            assert line.send(k, np.array([float(k), 0.0]))
        for row in line.receive(k):
            delivered.append((int(row[0]), k))
    for k in range(len(sends), len(sends) + delay + 1):
        for row in line.receive(k):
            delivered.append((int(row[0]), k))
    sent = [k for k, s in enumerate(sends) if s]
    assert [d[0] for d in delivered] == sent  # all of them, in order
    assert all(arrived - sent_at == delay for sent_at, arrived in delivered)


def test_full_queue_refuses_and_counts() -> None:
    line = DelayLine(10, n_fields=1, capacity=3)
    assert all(line.send(k, np.array([k])) for k in range(3))
    assert not line.send(3, np.array([3.0]))
    assert line.overflows == 1
    assert [r[0] for r in line.receive(12)] == [0.0, 1.0, 2.0]
