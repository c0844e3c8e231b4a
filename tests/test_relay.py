"""The relay's directions: the simulation's channel model on frames of bytes (no network here;
the two-process test in test_live.py runs the relay for real)."""

from __future__ import annotations

import numpy as np

from mmtele.channel.network import LinkParams
from mmtele.runtime.relay import RelayDirection


def _params(**kw: float) -> LinkParams:
    base = dict(delay=50.0, vary=0.0, vary_period=1.0, jitter=0.0, loss=0.0, burst_p_gb=0.0,
                burst_p_bg=0.0, burst_loss=0.0, duplicate=0.0, rate=np.inf, queue_ticks=100.0)
    base.update(kw)
    return LinkParams(**base)  # type: ignore[arg-type]


def _run(d: RelayDirection, n: int) -> list[tuple[int, bytes]]:
    out = []
    for k in range(n):
        d.push(k, k.to_bytes(4, "little"))
        out += [(k, f) for f in d.due(k)]
    return out


def test_frames_come_out_unchanged_after_the_delay_in_order() -> None:
    out = _run(RelayDirection(_params(), 256, np.random.default_rng(1)), 1000)
    assert len(out) == 950
    assert all(int.from_bytes(f, "little") == k - 50 for k, f in out)


def test_loss_and_duplication_follow_the_model_and_its_seed() -> None:
    a = _run(RelayDirection(_params(loss=0.1, duplicate=0.05), 256,
                            np.random.default_rng(2)), 20000)
    b = _run(RelayDirection(_params(loss=0.1, duplicate=0.05), 256,
                            np.random.default_rng(2)), 20000)
    assert a == b  # seeded: the same frames, the same ticks
    sent = {int.from_bytes(f, "little") for _, f in a}
    assert abs(1.0 - len(sent) / 19950 - 0.1) < 0.01  # about 10 % lost
    assert abs(len(a) / len(sent) - 1.05) < 0.01  # about 5 % duplicated


def test_old_frames_are_forgotten() -> None:
    d = RelayDirection(_params(delay=5.0), 64, np.random.default_rng(3))
    _run(d, 5000)
    assert len(d.frames) < d.keep + 10
