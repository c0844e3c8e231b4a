"""Round-trip latency of the live link on loopback: Zenoh (as the runtime uses it) against plain
UDP, in the same run.

A child process echoes both: a Zenoh peer republishing ``<prefix>/ping`` on ``<prefix>/pong``,
and a UDP socket on 127.0.0.1 sending every datagram back. The parent sends one frame at a time
(a parameter frame's size, 142 bytes) and times the round trip. Loopback only; a bounded number
of frames. Needs the ``live`` extra.

    python benchmarks/live_latency.py [--n 2000] [--json FILE]
"""

from __future__ import annotations

import argparse
import json
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np

from mmtele.runtime.wire import KIND_PARAMS, frame_size

SIZE = frame_size(KIND_PARAMS)


def echo(port_udp: int, endpoint: str) -> None:
    """Echo both links at once: Zenoh in its subscriber's callback, UDP in a blocking loop."""
    import zenoh

    from mmtele.runtime.transport import zenoh_config

    session = zenoh.open(zenoh_config(listen=[endpoint]))
    pong = session.declare_publisher("mmtele/latency/pong")
    done = threading.Event()

    def on_ping(sample: object) -> None:
        data = sample.payload.to_bytes()  # type: ignore[attr-defined]
        pong.put(data)
        if data == b"stop":
            done.set()
    sub = session.declare_subscriber("mmtele/latency/ping", on_ping)
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", port_udp))
    sock.settimeout(0.2)
    end = time.time() + 120.0
    while not done.is_set() and time.time() < end:
        try:
            data, addr = sock.recvfrom(2048)
            sock.sendto(data, addr)
        except TimeoutError:
            pass
    sub.undeclare()
    pong.undeclare()
    session.close()


def _pct(x: list[float]) -> dict[str, float]:
    a = np.array(x) * 1e6
    return {"p50_us": float(np.percentile(a, 50)), "p99_us": float(np.percentile(a, 99)),
            "max_us": float(a.max()), "n": len(x)}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=2000)
    parser.add_argument("--json")
    parser.add_argument("--echo", nargs=2, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.echo:
        echo(int(args.echo[0]), args.echo[1])
        return 0
    from mmtele.runtime.transport import ZenohLink

    def free(kind: int) -> int:
        with socket.socket(socket.AF_INET, kind) as s:
            s.bind(("127.0.0.1", 0))
            return int(s.getsockname()[1])
    port_udp, port_tcp = free(socket.SOCK_DGRAM), free(socket.SOCK_STREAM)
    endpoint = f"tcp/127.0.0.1:{port_tcp}"
    child = subprocess.Popen([sys.executable, __file__, "--echo", str(port_udp), endpoint])
    try:
        time.sleep(2.0)
        link = ZenohLink("mmtele/latency", send=["ping"], receive=["pong"], connect=[endpoint])
        got = threading.Event()
        link.subs.append(link.session.declare_subscriber("mmtele/latency/pong",
                                                         lambda _s: got.set()))
        frame = bytes(SIZE)
        zen: list[float] = []
        for _ in range(200):  # until the peers have met
            got.clear()
            link.put("ping", frame)
            if got.wait(0.05):
                break
        for _ in range(args.n):
            got.clear()
            t0 = time.perf_counter()
            link.put("ping", frame)
            if got.wait(1.0):
                zen.append(time.perf_counter() - t0)
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        sock.settimeout(1.0)
        udp: list[float] = []
        for _ in range(args.n):
            t0 = time.perf_counter()
            sock.sendto(frame, ("127.0.0.1", port_udp))
            try:
                sock.recvfrom(2048)
                udp.append(time.perf_counter() - t0)
            except TimeoutError:
                pass
        link.put("ping", b"stop")
        link.close()
    finally:
        child.wait(timeout=30)
        if child.poll() is None:
            child.kill()
    z, u = _pct(zen), _pct(udp)
    print(f"round trip on loopback, {SIZE}-byte frames (us)")
    print(f"  Zenoh pub/sub (mmtele.runtime.transport)   p50 {z['p50_us']:8.1f}   "
          f"p99 {z['p99_us']:8.1f}   max {z['max_us']:9.1f}   ({z['n']} frames)")
    print(f"  plain UDP socket                           p50 {u['p50_us']:8.1f}   "
          f"p99 {u['p99_us']:8.1f}   max {u['max_us']:9.1f}   ({u['n']} frames)")
    print(f"  Zenoh / UDP at the median: x{z['p50_us'] / u['p50_us']:.1f}")
    if args.json:
        Path(args.json).write_text(json.dumps({"zenoh": z, "udp": u}, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
