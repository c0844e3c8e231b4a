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

    python benchmarks/live_latency.py [--n 3000] [--two-hosts] [--json FILE]
"""

from __future__ import annotations

import argparse
import json
import os
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np

from mmtele.runtime.auth import Tagger
from mmtele.runtime.wire import KIND_PARAMS, frame_size

SIZE = frame_size(KIND_PARAMS)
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
    mpong = session.declare_publisher("bench/mmtele/pong")
    inbox, outbox = Inbox(), Outbox()
    sender = OutboxSender(outbox, lambda frame: mpong.put(tagger.seal(frame)))

    def on_mmtele(sample: Any) -> None:  # the guard's common case, then the tick's write
        arrival = time.perf_counter()
        msg = tagger.open(sample.payload.to_bytes())
        if msg is None:
            return
        inbox.push(arrival, msg)
        _write(outbox, msg)

    subs = [session.declare_subscriber("bench/bare/ping", on_bare),
            session.declare_subscriber("bench/mmtele/ping", on_mmtele)]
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
    sender.close()
    for s in subs:
        s.undeclare()
    session.close()


def _write(outbox: Any, frame: bytes) -> None:
    """What a side's compiled tick does to send: the frame into the ring, the count raised, the
    sender woken."""
    cap = outbox.data.shape[0]
    i = int(outbox.idx[0]) % cap
    outbox.data[i, :len(frame)] = np.frombuffer(frame, dtype=np.uint8)
    outbox.length[i] = len(frame)
    outbox.idx[0] += 1
    os.eventfd_write(outbox.fd, 1)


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


def zenoh_links(endpoint: str, transport: str, n: int, tls: Any) -> dict[str, Any]:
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
        frame = bytearray(SIZE)
        for _ in range(400):  # until the peers have met
            got.clear()
            ping.put(b"hello")
            if got.wait(0.05):
                break
        t0 = time.perf_counter()
        for k in range(n):
            _pace(k, t0)
            _stamp(frame, time.perf_counter())
            ping.put(bytes(frame))
        time.sleep(0.2)
        out["bare_zenoh"] = _pct(bare)
        sub.undeclare()
        # mmtele's: the outbox, the sender with the tag; the guard's receive path, the inbox
        tagger = Tagger(KEY)
        mping = session.declare_publisher("bench/mmtele/ping")
        inbox, outbox = Inbox(), Outbox()
        sender = OutboxSender(outbox, lambda f: mping.put(tagger.seal(f)))
        met = threading.Event()

        def on_mpong(sample: Any) -> None:
            arrival = time.perf_counter()
            msg = tagger.open(sample.payload.to_bytes())
            if msg is not None:
                inbox.push(arrival, msg)
                met.set()
        msub = session.declare_subscriber("bench/mmtele/pong", on_mpong)
        for _ in range(400):
            met.clear()
            _write(outbox, bytes(frame))
            if met.wait(0.05):
                break
        time.sleep(0.1)
        first = int(inbox.idx[0])
        written = np.zeros(n)
        t0 = time.perf_counter()
        for k in range(n):
            _pace(k, t0)
            written[k] = time.perf_counter()
            _stamp(frame, written[k])
            _write(outbox, bytes(frame))
        time.sleep(0.2)
        cap = inbox.data.shape[0]
        rtt = []
        for j in range(max(first, int(inbox.idx[0]) - cap), int(inbox.idx[0])):
            i = j % cap
            sent = float(np.frombuffer(inbox.data[i, 8:16].tobytes(), dtype=np.float64)[0])
            if sent >= t0:
                rtt.append(float(inbox.arrival[i]) - sent)
        # the inbox keeps its newest frames only: the figures are of those
        out["mmtele_link"] = _pct(rtt)
        sender.close()
        msub.undeclare()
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


def run(n: int, here: list[str], host: str, tls_echo: list[str], tls_here: Any) -> dict:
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
            res[transport] = zenoh_links(endpoint, transport, n, tls_here)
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
        for name, label in (("bare_zenoh", "bare Zenoh"), ("mmtele_link", "mmtele's link")):
            z = res[transport][name]
            print(f"  {label + ', ' + transport + ' transport':44s} p50 {z['p50_us']:7.1f}  "
                  f"p99 {z['p99_us']:7.1f}  ({z['n']} frames)")
        r = res[transport]["mmtele_link"]["p50_us"] / res[transport]["bare_zenoh"]["p50_us"]
        res[transport]["ratio_p50"] = r
        print(f"  mmtele's link / bare Zenoh at p50, {transport}: x{r:.2f}")
    f = res["lowlatency"]["bare_zenoh"]["p50_us"] / u["p50_us"]
    res["bare_over_udp_p50"] = f
    print(f"  bare Zenoh (lowlatency) / plain UDP at p50: x{f:.2f}")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=3000)
    parser.add_argument("--two-hosts", action="store_true",
                        help="the echo in a network namespace of its own, over TLS (root)")
    parser.add_argument("--json")
    parser.add_argument("--echo", nargs="+", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.echo:
        echo(int(args.echo[0]), args.echo[1], args.echo[2], args.echo[3:])
        return 0
    out: dict[str, Any] = {"loopback": run(args.n, [], "127.0.0.1", [], None)}
    report(out["loopback"], "loopback")
    if args.two_hosts:
        import tempfile

        from mmtele.runtime import netns

        with netns.Hosts(routed=True) as hosts, tempfile.TemporaryDirectory() as tmp:
            certs = netns.certificates(Path(tmp), hosts)
            # the ping in the operator's namespace, the echo in the robot's: two veth pairs and
            # the relay's namespace's kernel between them
            inner = [*hosts.wrap("master"), sys.executable, __file__, "--inner-two-hosts",
                     str(args.n), hosts.address["slave"], str(Path(tmp) / "ca.pem"),
                     *map(str, certs["master"]), *map(str, certs["slave"]),
                     " ".join(hosts.wrap("slave"))]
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
    n, host, ca, cert, key, e_cert, e_key, wrap = argv
    from mmtele.runtime.transport import TlsFiles

    tls = TlsFiles(Path(ca), Path(cert), Path(key), True)
    res = run(int(n), wrap.split(), host, [ca, e_cert, e_key], tls)
    print(json.dumps(res))
    return 0


if __name__ == "__main__":
    if len(sys.argv) > 1 and sys.argv[1] == "--inner-two-hosts":
        sys.exit(inner_two_hosts(sys.argv[2:]))
    sys.exit(main())
