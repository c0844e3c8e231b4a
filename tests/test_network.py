"""The realistic link: each impairment, the receiver's rules, the deadband."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mmtele.channel.network import LinkParams, LinkStat, link_draws, link_pop, link_send, link_state
from mmtele.channel.packets import KIND_COMMAND, KIND_PARAMS, CommandPacket
from mmtele.channel.policy import deadband_should_send
from mmtele.channel.receiver import (
    R_DUPLICATE,
    R_FUTURE,
    R_LATE,
    R_OUT_OF_ORDER,
    R_RANGE,
    R_SESSION,
    R_WRONG_KIND,
    rx_counts,
    rx_expect,
    rx_rule,
    rx_state,
)

IDEAL = LinkParams(delay=10.0, vary=0.0, vary_period=0.0, jitter=0.0, loss=0.0, burst_p_gb=0.0,
                   burst_p_bg=0.0, burst_loss=0.0, duplicate=0.0, rate=math.inf,
                   queue_ticks=math.inf)


def _run(p: LinkParams, n: int = 5000, seed: int = 1, capacity: int = 4096):  # type: ignore[no-untyped-def]
    st = link_state(capacity, 2, link_draws(np.random.default_rng(seed), n))
    arrivals: list[tuple[int, int]] = []
    out = np.empty(2)
    for k in range(n + 400):
        if k < n:
            link_send(k, np.array([float(k), float(k)]), p, st)
        while link_pop(k, st, out):
            arrivals.append((int(out[0]), k))
    return st, arrivals


def test_ideal_link_is_a_constant_delay() -> None:
    st, arr = _run(IDEAL)
    assert [a for a, _ in arr] == list(range(5000))
    assert all(t - s == 10 for s, t in arr)


def test_independent_loss_rate() -> None:
    st, arr = _run(IDEAL._replace(loss=0.05), n=20000)
    assert st.stat[LinkStat.LOST] / 20000 == pytest.approx(0.05, abs=0.005)
    assert len(arr) + st.stat[LinkStat.LOST] == 20000


def test_gilbert_elliott_losses_come_in_bursts() -> None:
    # stationary bad fraction p_gb / (p_gb + p_bg) = 0.01 / 0.11 = 9 %, mean burst 10 packets
    p = IDEAL._replace(burst_p_gb=0.01, burst_p_bg=0.1, burst_loss=1.0, loss=0.0)
    st, arr = _run(p, n=50000)
    got = {s for s, _ in arr}
    lost = np.array([k not in got for k in range(50000)])
    rate = lost.mean()
    assert rate == pytest.approx(0.01 / 0.11, rel=0.15)
    starts = np.flatnonzero(lost[1:] & ~lost[:-1])
    mean_burst = lost.sum() / max(starts.size, 1)
    assert mean_burst > 5.0  # independent loss at 9 % would give bursts of 1.1


def test_jitter_reorders_and_never_delivers_early() -> None:
    st, arr = _run(IDEAL._replace(jitter=3.0))
    delays = np.array([t - s for s, t in arr])
    assert delays.min() >= 0 and abs(delays.mean() - 10.0) < 0.2
    seqs = [s for s, _ in arr]
    assert any(b < a for a, b in zip(seqs, seqs[1:], strict=False))  # some arrive out of order
    assert sorted(seqs) == list(range(5000))


def test_time_varying_delay_follows_its_sinusoid() -> None:
    st, arr = _run(IDEAL._replace(delay=50.0, vary=20.0, vary_period=1000.0))
    d = {s: t - s for s, t in arr}
    assert d[250] == 70 and d[750] == 30


def test_duplication_rate() -> None:
    st, arr = _run(IDEAL._replace(duplicate=0.1), n=20000)
    assert st.stat[LinkStat.DUPLICATED] / 20000 == pytest.approx(0.1, abs=0.01)
    assert len(arr) == 20000 + st.stat[LinkStat.DUPLICATED]


def test_bandwidth_cap_queues_then_drops() -> None:
    # 1 packet per tick offered, 0.5 per tick carried: the queue grows until it overflows
    st, arr = _run(IDEAL._replace(rate=0.5, queue_ticks=100.0), n=2000)
    delays = np.array([t - s for s, t in arr])
    assert delays.max() <= 10 + 101 and delays.max() > 100
    assert st.stat[LinkStat.OVERFLOW] > 800
    per_tick = len(arr) / (arr[-1][1] - arr[0][1])
    assert per_tick == pytest.approx(0.5, rel=0.05)


def test_draws_make_a_run_reproducible() -> None:
    p = IDEAL._replace(jitter=2.0, loss=0.1, duplicate=0.05)
    assert _run(p, seed=3)[1] == _run(p, seed=3)[1]
    assert _run(p, seed=3)[1] != _run(p, seed=4)[1]


def test_receiver_rules() -> None:
    rx = rx_state(KIND_COMMAND, 0.050, future=0.020)
    b = rx.box

    def take(seq: int, stamp: float, now: float, session: int = 7,
             kind: int = KIND_COMMAND, x: float = 0.4) -> int:
        row = np.zeros(int(CommandPacket.N_FIELDS))
        row[0], row[1], row[CommandPacket.P] = seq, stamp, x
        return rx_rule(rx.i, rx.seq, rx.f, b.lo, b.hi, b.nan_ok, b.speed, kind,
                       np.uint64(session), row, row.shape[0], now)

    assert take(5, 0.100, 0.110) == 0
    assert take(5, 0.100, 0.111) == R_DUPLICATE
    assert take(4, 0.099, 0.112) == R_OUT_OF_ORDER
    assert take(9, 0.010, 0.112) == R_LATE
    assert take(8, 0.105, 0.113, kind=KIND_PARAMS) == R_WRONG_KIND
    assert take(9, 3.113, 0.113) == R_FUTURE  # 3 s ahead
    assert take(9, 1e12, 0.113) == R_FUTURE
    assert take(9, 0.112, 0.113, x=np.nan) == R_RANGE
    assert take(6, 0.101, 0.113) == 0  # none of the refused changed the reference
    # a new session is taken as its first, whatever its sequence number or stamp order
    assert take(1, 0.090, 0.113, session=8) == 0
    # once a handshake names the session, any other is refused, and stamps are taken into the
    # receiver's clock by the offset
    rx_expect(rx, 9, offset=-10.0)
    assert take(2, 0.111, 0.113, session=8) == R_SESSION
    assert take(1, 10.110, 0.113, session=9) == 0  # stamped 10 s ahead by the sender's clock
    assert take(2, 10.200, 0.113, session=9) == R_FUTURE
    c = rx_counts(rx)
    assert c["accepted"] == 4 and int(rx.seq[0]) == 1
    assert [c[r] for r in ("wrong_kind", "other_session", "duplicate", "out_of_order", "late",
                           "future", "range")] == [1, 1, 1, 1, 1, 3, 1]


def test_deadband_sends_on_a_weber_step_or_the_keepalive() -> None:
    last = np.array([100.0, 1.5])
    assert not deadband_should_send(np.array([104.0, 1.5]), last, 10, 0, 0.05, 100)
    assert deadband_should_send(np.array([106.0, 1.5]), last, 10, 0, 0.05, 100)
    assert deadband_should_send(np.array([100.0, 1.6]), last, 10, 0, 0.05, 100)
    assert deadband_should_send(np.array([100.0, 1.5]), last, 100, 0, 0.05, 100)
    assert deadband_should_send(np.array([np.nan, 1.5]), last, 10, 0, 0.05, 100)
