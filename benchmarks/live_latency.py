"""Round-trip latency of the live link, against bare Zenoh in the same configuration and plain
UDP, in the same run.

Three links, each a ping-pong between this process and an echo process, at the live sides' rate
(one frame per millisecond, a parameter frame's size: 146 bytes plus the key's tag):

- **plain UDP**: a datagram and its echo, blocking sockets (the floor of any link here);
- **bare Zenoh**: a publisher, and a subscriber whose callback republishes the sample, on each
  end; the round trip is taken in the pong's callback;
- **mmtele's link**: what a live side runs, on both ends. The frame is written into an
  :class:`~mmtele.runtime.transport.Outbox` (as a side's compiled tick writes it), sent by the
  link's sender (:class:`~mmtele.runtime.transport.OutboxSender`) with the key's tag, taken by
  the subscriber into the receive path of a side's guard (the tag checked, the frame stored in
  an :class:`~mmtele.runtime.transport.Inbox` with its arrival time). The echo end writes each
  frame it takes back into its own outbox at once, as if its tick ran then; the round trip is
  the arrival time in this end's inbox minus the time of the write. The ticks' own wait (up to a
  period until a side's next tick reads its inbox) is not in it: that is the clock's, not the
  link's.

Both Zenoh links run in each transport configuration the runtime offers (``--transport``):
``lowlatency`` (the runtime's default) and ``default`` (Zenoh's). With ``--two-hosts`` (root)
the echo runs in a network namespace of its own, joined to this one's by a veth pair
(:mod:`mmtele.runtime.netns`), over TLS: a real IP path, not loopback.

Loopback (or the test's own namespaces) only; a bounded number of frames. Needs the ``live``
extra.

Bare Zenoh and mmtele's link take turns (``--rounds``, each ``n / rounds`` frames), so that a
change in the host's load falls on both; each round's ratio is reported beside the ratio over
all frames. Every frame of a round is counted on both links.

    python benchmarks/live_latency.py [--n 3000] [--rounds 6] [--two-hosts] [--json FILE]
"""

from __future__ import annotations

import argparse
import json
import socket
import struct
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np
from numba import njit, objmode

from mmtele.runtime.auth import Tagger
from mmtele.runtime.clock import CLOCK_MONOTONIC, notify, now_ns, sleep_until, store_release
from mmtele.runtime.wire import KIND_PARAMS, frame_size

SIZE = frame_size(KIND_PARAMS)
PATHS = ("mmtele", "inline")
"""mmtele's link as the runtime sends (its sending thread, woken through an eventfd), and, for
what that hand-off costs, a loop that sends each frame itself through objmode. The runtime does
not offer the second: the low-latency transport's send can block for seconds when a peer stops
reading, and a loop that sent would stop its clock for as long (``docs/runtime.md``)."""
STAMP = struct.Struct("<d")  # a frame's stamp at byte 8, read on the send path without numpy
KEY = bytes(range(32))  # a benchmark's key: both ends hold it
PERIOD = 1e-3


def _stamp(frame: bytearray, t: float) -> None:
    frame[8:16] = np.float64(t).tobytes()


def echo(port_udp: int, endpoint: str, transport: str, tls: list[str]) -> None:
    """Echo all three links at once, until told to stop (or two minutes)."""
    import zenoh

    from mmtele.runtime.transport import Inbox, Outbox, OutboxSender, TlsFiles, zenoh_config

    t = TlsFiles(Path(tls[0]), Path(tls[1]), Path(tls[2]), True) if tls else None
    session = zenoh.open(zenoh_config(listen=[endpoint], tls=t,
                                      lowlatency=transport == "lowlatency"))
    done = threading.Event()
    pong = session.declare_publisher("bench/bare/pong")

    def on_bare(sample: Any) -> None:
        data = sample.payload.to_bytes()
        pong.put(data)
        if data == b"stop":
            done.set()

    tagger = Tagger(KEY)
    scratch = Outbox()  # compile the tick's write before the first frame
    _tick_write(scratch.data, scratch.length, scratch.idx, scratch.fd, scratch.one,
                np.zeros(SIZE, np.uint8), False)
    subs = [session.declare_subscriber("bench/bare/ping", on_bare)]
    senders = []
    for path in PATHS:
        pong_pub = session.declare_publisher(f"bench/{path}/pong")
        inbox, outbox = Inbox(), Outbox()

        def seal(f: bytes, p: Any = pong_pub) -> None:
            p.put(tagger.seal(f))
        inline = LoopSender(outbox, seal) if path == "inline" else None
        if inline is None:
            senders.append(OutboxSender(outbox, seal))
        push = _pusher(outbox, inline, in_loop=False)

        def on_mmtele(sample: Any, inbox: Any = inbox, push: Any = push) -> None:
            arrival = time.perf_counter()  # the guard's common case, then the tick's write
            msg = tagger.open(sample.payload.to_bytes())
            if msg is None:
                return
            inbox.push(arrival, msg)
            push(msg)
        subs.append(session.declare_subscriber(f"bench/{path}/ping", on_mmtele))
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind((endpoint.split("/")[1].rsplit(":", 1)[0], port_udp))
    sock.settimeout(0.2)
    end = time.time() + 120.0
    while not done.is_set() and time.time() < end:
        try:
            data, addr = sock.recvfrom(2048)
            sock.sendto(data, addr)
        except TimeoutError:
            pass
    for sender in senders:
        sender.close()
    for s in subs:
        s.undeclare()
    session.close()


class LoopSender:
    """An outbox's frames sent from the thread that wrote them (the benchmark's ``inline``)."""

    def __init__(self, outbox: Any, send: Any) -> None:
        self.outbox, self.send = outbox, send

    def flush(self) -> None:
        for data in self.outbox.take():
            self.send(data)


_INLINE: dict[int, Any] = {}  # the loop senders, by slot, for the compiled loop's objmode call


def _flush(slot: int) -> None:
    _INLINE[slot]()


@njit(nogil=True)
def _send_from_loop(slot: int) -> None:
    """What a loop that sent its frames itself would do after a tick that wrote one: take the
    interpreter's lock (objmode, from code that runs without it) and send."""
    with objmode():
        _flush(slot)


def _pusher(outbox: Any, inline: Any, in_loop: bool = True) -> Any:
    """How a tick hands a frame to the link: into the ring and a wake for the sending thread,
    or (``inline``, a LoopSender) into the ring and sent at once: through objmode from a
    compiled loop's code (``in_loop``), or directly by a thread that holds the lock (the echo's
    callback). The echo's write is compiled code that runs without the lock, as the other
    side's tick would write it, so that the woken sender does not wait for the lock on the
    callback that wrote."""
    ob = (outbox.data, outbox.length, outbox.idx, outbox.fd, outbox.one)
    if inline is None:
        return lambda frame: _tick_write(*ob, np.frombuffer(frame, np.uint8), True)
    slot = id(inline)
    _INLINE[slot] = inline.flush

    def push(frame: bytes) -> None:
        _tick_write(*ob, np.frombuffer(frame, np.uint8), False)
        if in_loop:
            _send_from_loop(slot)
        else:
            inline.flush()
    return push


@njit(nogil=True)
def _ping_loop(n: int, t0_ns: int, ob: Any, ob_len: Any, ob_idx: Any, fd: int, one: Any,
               frame: Any, stamp: Any, inline: bool, slot: int, ts: Any) -> None:
    """The ping end of mmtele's link as a side's compiled loop runs it, without the lock:
    sleep to each millisecond, stamp the frame, write it into the outbox ring, and wake the
    sending thread, or (``inline``) send it from here through objmode."""
    raw = stamp.view(np.uint8)
    for k in range(n):
        sleep_until(t0_ns + k * 1_000_000, ts)
        stamp[0] = now_ns(CLOCK_MONOTONIC, ts) * 1e-9  # time.perf_counter's clock
        for j in range(8):
            frame[8 + j] = raw[j]
        _tick_write(ob, ob_len, ob_idx, fd, one, frame, not inline)
        if inline:
            with objmode():
                _flush(slot)


@njit(nogil=True)
def _tick_write(ob: Any, ob_len: Any, ob_idx: Any, fd: int, one: Any, frame: Any,
                wake: bool) -> None:
    """What a side's compiled tick does to send (:func:`mmtele.runtime.ticks.outbox_push`): the
    frame into the ring, the count raised, the sender woken."""
    w = ob_idx[0]
    i = w % ob.shape[0]
    for j in range(frame.shape[0]):
        ob[i, j] = frame[j]
    ob_len[i] = frame.shape[0]
    store_release(ob_idx, 0, w + 1)
    if wake:
        notify(fd, one)


def _pct(x: list[float]) -> dict[str, float]:
    a = np.array(x) * 1e6
    if a.size == 0:
        return {"p50_us": float("nan"), "p99_us": float("nan"), "max_us": float("nan"), "n": 0}
    return {"p50_us": float(np.percentile(a, 50)), "p99_us": float(np.percentile(a, 99)),
            "max_us": float(a.max()), "n": int(a.size)}


def _pace(k: int, t0: float) -> None:
    """Until the k-th period from ``t0`` (a side's rate: one frame per millisecond)."""
    delay = t0 + k * PERIOD - time.perf_counter()
    if delay > 0:
        time.sleep(delay)


def _ping_bare(ping: Any, bare: list[float], n: int) -> None:
    frame = bytearray(SIZE)
    t0 = time.perf_counter()
    for k in range(n):
        _pace(k, t0)
        _stamp(frame, time.perf_counter())
        ping.put(bytes(frame))
    time.sleep(0.1)  # the last pongs


def _ping_mmtele(outbox: Any, inline: Any, inbox: Any, n: int) -> list[float]:
    first = int(inbox.idx[0])
    slot = id(inline) if inline is not None else 0
    _ping_loop(n, time.perf_counter_ns() + 1_000_000, outbox.data, outbox.length, outbox.idx,
               outbox.fd, outbox.one, np.zeros(SIZE, dtype=np.uint8), np.zeros(1),
               inline is not None, slot, np.zeros(2, dtype=np.int64))
    time.sleep(0.1)
    rtt = []
    for j in range(first, int(inbox.idx[0])):  # the inbox holds every frame of the run
        i = j % inbox.data.shape[0]
        sent = float(np.frombuffer(inbox.data[i, 8:16].tobytes(), dtype=np.float64)[0])
        rtt.append(float(inbox.arrival[i]) - sent)
    return rtt


def zenoh_links(endpoint: str, transport: str, n: int, tls: Any, rounds: int) -> dict[str, Any]:
    """Bare Zenoh and mmtele's link, ``rounds`` times one right after the other (``n / rounds``
    frames each), so that a change in the host's load falls on both: every round's p50s, their
    ratio, and the percentiles over all the frames."""
    import zenoh

    from mmtele.runtime.transport import Inbox, Outbox, OutboxSender, zenoh_config

    session = zenoh.open(zenoh_config(connect=[endpoint], tls=tls,
                                      lowlatency=transport == "lowlatency"))
    out: dict[str, Any] = {}
    try:
        # bare: put, and the pong's callback takes the time
        ping = session.declare_publisher("bench/bare/ping")
        bare: list[float] = []
        got = threading.Event()

        def on_pong(sample: Any) -> None:
            t = time.perf_counter()
            data = sample.payload.to_bytes()
            if len(data) == SIZE:
                bare.append(t - float(np.frombuffer(data[8:16], dtype=np.float64)[0]))
            got.set()
        sub = session.declare_subscriber("bench/bare/pong", on_pong)
        # mmtele's: the outbox, the sender with the tag; the guard's receive path, the inbox
        tagger = Tagger(KEY)
        per = max(n // rounds, 1)
        paths = {}
        for path in PATHS:
            mping = session.declare_publisher(f"bench/{path}/ping")
            inbox, outbox = Inbox(capacity=per + 1024), Outbox()
            handoff: list[float] = []

            def send(f: bytes, pub: Any = mping, h: list[float] = handoff) -> None:
                # the send: how long after the tick's write
                h.append(time.perf_counter() - STAMP.unpack_from(f, 8)[0])
                pub.put(tagger.seal(f))
            inline = LoopSender(outbox, send) if path == "inline" else None
            sender = OutboxSender(outbox, send) if inline is None else None
            met = threading.Event()

            def on_mpong(sample: Any, inbox: Any = inbox, met: Any = met) -> None:
                arrival = time.perf_counter()
                msg = tagger.open(sample.payload.to_bytes())
                if msg is not None:
                    inbox.push(arrival, msg)
                    met.set()
            msub = session.declare_subscriber(f"bench/{path}/pong", on_mpong)
            _pusher(outbox, inline)  # registers the inline sender for the loop's objmode
            paths[path] = (inbox, (outbox, inline), handoff, sender, msub, met)
        for _ in range(400):  # until the peers have met, on every link
            got.clear()
            for p in paths.values():
                p[5].clear()
                _ping_mmtele(*p[1], p[0], 1)
            ping.put(b"hello")
            if got.wait(0.05) and all(p[5].wait(0.05) for p in paths.values()):
                break
        time.sleep(0.1)
        bare.clear()
        for p in paths.values():
            p[2].clear()
        all_bare: list[float] = []
        rtts: dict[str, list[float]] = {path: [] for path in paths}
        ratios: dict[str, list[float]] = {path: [] for path in paths}
        for _ in range(rounds):
            _ping_bare(ping, bare, per)
            for path, p in paths.items():
                rtt = _ping_mmtele(*p[1], p[0], per)
                if bare and rtt:
                    ratios[path].append(float(np.median(rtt) / np.median(bare)))
                rtts[path] += rtt
            all_bare += bare
            bare.clear()
        out["bare_zenoh"] = _pct(all_bare)
        for path, label in (("mmtele", "mmtele_link"), ("inline", "mmtele_link_inline")):
            inbox, push, handoff, sender, msub, _ = paths[path]
            out[label] = _pct(rtts[path])
            out[label]["round_ratios_p50"] = ratios[path]
            out[label]["sender_handoff"] = _pct(handoff)
            if sender is not None:
                sender.close()
            msub.undeclare()
        sub.undeclare()
        ping.put(b"stop")
        time.sleep(0.1)
    finally:
        session.close()
    return out


def udp_link(host: str, port: int, n: int) -> dict[str, float]:
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.settimeout(1.0)
    frame = bytes(SIZE)
    udp: list[float] = []
    t0 = time.perf_counter()
    for k in range(n):
        _pace(k, t0)
        s = time.perf_counter()
        sock.sendto(frame, (host, port))
        try:
            sock.recvfrom(2048)
            udp.append(time.perf_counter() - s)
        except TimeoutError:
            pass
    return _pct(udp)


def _free(kind: int, host: str) -> int:
    with socket.socket(socket.AF_INET, kind) as s:
        s.bind((host, 0))
        return int(s.getsockname()[1])


def run(n: int, here: list[str], host: str, tls_echo: list[str], tls_here: Any,
        rounds: int) -> dict:
    """Every link in every configuration; the echo started with ``here`` (a namespace's prefix,
    or nothing) on ``host``."""
    res: dict[str, Any] = {}
    scheme = "tls" if tls_echo else "tcp"
    for transport in ("lowlatency", "default"):
        port_udp, port_tcp = (_free(socket.SOCK_DGRAM, "127.0.0.1"),
                              _free(socket.SOCK_STREAM, "127.0.0.1"))
        endpoint = f"{scheme}/{host}:{port_tcp}"
        child = subprocess.Popen([*here, sys.executable, __file__, "--echo", str(port_udp),
                                  endpoint, transport, *tls_echo])
        try:
            time.sleep(2.5)
            if transport == "lowlatency":  # before the Zenoh links, whose end stops the echo
                res["udp"] = udp_link(host, port_udp, n)
            res[transport] = zenoh_links(endpoint, transport, n, tls_here, rounds)
        finally:
            try:
                child.wait(timeout=30)
            except subprocess.TimeoutExpired:
                child.kill()
    return res


def report(res: dict[str, Any], where: str) -> None:
    u = res["udp"]
    print(f"round trip, {where}, {SIZE}-byte frames at 1 kHz (us)")
    print(f"  {'plain UDP':44s} p50 {u['p50_us']:7.1f}  p99 {u['p99_us']:7.1f}  "
          f"({u['n']} frames)")
    for transport in ("lowlatency", "default"):
        z = res[transport]["bare_zenoh"]
        print(f"  {'bare Zenoh, ' + transport + ' transport':52s} p50 {z['p50_us']:7.1f}  "
              f"p99 {z['p99_us']:7.1f}  ({z['n']} frames)")
        for name, label in (("mmtele_link", "mmtele's link (its sending thread)"),
                            ("mmtele_link_inline", "a loop that sent itself (not offered)")):
            m = res[transport][name]
            r = m["p50_us"] / z["p50_us"]
            m["ratio_p50"] = r
            rr = m["round_ratios_p50"]
            h = m["sender_handoff"]
            print(f"  {label:52s} p50 {m['p50_us']:7.1f}  p99 {m['p99_us']:7.1f}  "
                  f"({m['n']} frames)")
            print(f"    / bare Zenoh at p50: x{r:.2f} over all frames, round by round median "
                  f"x{np.median(rr):.2f} (x{min(rr):.2f} to x{max(rr):.2f}, {len(rr)} rounds); "
                  f"the tick's write to the send at this end p50 {h['p50_us']:.1f} "
                  f"p99 {h['p99_us']:.1f}")
    f = res["lowlatency"]["bare_zenoh"]["p50_us"] / u["p50_us"]
    res["bare_over_udp_p50"] = f
    print(f"  bare Zenoh (lowlatency) / plain UDP at p50: x{f:.2f}")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=3000)
    parser.add_argument("--rounds", type=int, default=6,
                        help="bare Zenoh and mmtele's link take turns this many times")
    parser.add_argument("--two-hosts", action="store_true",
                        help="the echo in a network namespace of its own, over TLS (root)")
    parser.add_argument("--json")
    parser.add_argument("--echo", nargs="+", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.echo:
        echo(int(args.echo[0]), args.echo[1], args.echo[2], args.echo[3:])
        return 0
    out: dict[str, Any] = {"loopback": run(args.n, [], "127.0.0.1", [], None, args.rounds)}
    report(out["loopback"], "loopback")
    if args.two_hosts:
        import tempfile

        from mmtele.runtime import netns

        with netns.Hosts(routed=True) as hosts, tempfile.TemporaryDirectory() as tmp:
            certs = netns.certificates(Path(tmp), hosts)
            # the ping in the operator's namespace, the echo in the robot's: two veth pairs and
            # the relay's namespace's kernel between them
            inner = [*hosts.wrap("operator"), sys.executable, __file__, "--inner-two-hosts",
                     str(args.n), str(args.rounds), hosts.address["robot"],
                     str(Path(tmp) / "ca.pem"),
                     *map(str, certs["operator"]), *map(str, certs["robot"]),
                     " ".join(hosts.wrap("robot"))]
            r = subprocess.run(inner, capture_output=True, text=True, timeout=600)
            if r.returncode != 0:
                print(r.stderr, file=sys.stderr)
                return 1
            out["two_hosts"] = json.loads(r.stdout.splitlines()[-1])
        report(out["two_hosts"], "two namespaces, two veth pairs, TLS")
    if args.json:
        Path(args.json).write_text(json.dumps(out, indent=2) + "\n")
    return 0


def inner_two_hosts(argv: list[str]) -> int:
    """In the operator's namespace: every link to an echo in the robot's, over the route
    through the relay's namespace."""
    n, rounds, host, ca, cert, key, e_cert, e_key, wrap = argv
    from mmtele.runtime.transport import TlsFiles

    tls = TlsFiles(Path(ca), Path(cert), Path(key), True)
    res = run(int(n), wrap.split(), host, [ca, e_cert, e_key], tls, int(rounds))
    print(json.dumps(res))
    return 0


if __name__ == "__main__":
    if len(sys.argv) > 1 and sys.argv[1] == "--inner-two-hosts":
        sys.exit(inner_two_hosts(sys.argv[2:]))
    sys.exit(main())
