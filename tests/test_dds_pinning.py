"""Cyclone DDS's sockets held to loopback: a loopback participant's every UDP socket is held to
``lo``, and a socket so held takes nothing from another host while one beside it, not held, takes
every datagram (in two network namespaces joined by a veth pair: root only, skipped elsewhere).
Counted by the receiving process, not timed."""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap

import pytest

pytest.importorskip("cyclonedds")

from mmtele.runtime import netns  # noqa: E402

SOCKETS = textwrap.dedent("""
    import json, os, socket
    from mmtele.ros2.domain import HELD, participant
    from mmtele.ros2.pinning import held_to, udp_sockets
    from mmtele.ros2.source import TopicSource
    TopicSource(participant(0), "/force_sensor_ros/Force")
    out = []
    for fd in udp_sockets().values():
        s = socket.socket(fileno=os.dup(fd))
        if s.type == socket.SOCK_DGRAM:
            out.append([s.getsockname()[1], held_to(fd)])
        s.close()
    print(json.dumps({"held": HELD[0], "sockets": out}))
""")


def test_a_loopback_participants_every_udp_socket_is_held_to_loopback() -> None:
    r = subprocess.run([sys.executable, "-c", SOCKETS], capture_output=True, text=True,
                       timeout=60)
    assert r.returncode == 0, r.stderr
    got = json.loads(r.stdout)
    assert got["held"]["not_held"] is None and got["held"]["device"] == "lo"
    ports = {p for p, _ in got["sockets"]}
    assert len(ports) >= 2, got  # its discovery and data ports, at least
    assert all(dev == "lo" for _, dev in got["sockets"]), got
    assert r.stderr == "", r.stderr  # nothing warned


RECEIVER = textwrap.dedent("""
    import socket, sys
    from mmtele.ros2.pinning import pin_new, udp_sockets
    before = udp_sockets()
    held = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    held.bind(("0.0.0.0", 7498))
    ports, why = pin_new(before, "lo")
    assert why is None and ports == [7498], (ports, why)
    free = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    free.bind(("0.0.0.0", 7499))
    print("ready", flush=True)
    sys.stdin.readline()  # the sender has sent
    counts = []
    for s in (held, free):
        s.setblocking(False)
        n = 0
        while True:
            try:
                s.recv(64)
            except BlockingIOError:
                break
            n += 1
        counts.append(n)
    print(*counts, flush=True)
""")

WHY = netns.available()


@pytest.mark.netns
@pytest.mark.skipif(WHY is not None, reason=str(WHY))
def test_a_socket_held_to_loopback_takes_nothing_from_another_host() -> None:
    with netns.Hosts() as hosts:
        rx = subprocess.Popen([*hosts.wrap("relay"), sys.executable, "-c", RECEIVER],
                              stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
        try:
            assert rx.stdout is not None and rx.stdin is not None
            assert rx.stdout.readline().strip() == "ready"
            to = hosts.address["relay_operator"]
            send = (f"import socket; s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)\n"
                    f"for i in range(50):\n"
                    f"    s.sendto(b'x', ('{to}', 7498)); s.sendto(b'x', ('{to}', 7499))\n")
            subprocess.run([*hosts.wrap("operator"), sys.executable, "-c", send], check=True,
                           timeout=30)
            # a datagram on a veth pair is in its receiver's queue once the sender returns
            # from sendto; the receiver reads its queue only after this line
            out, _ = rx.communicate("sent\n", timeout=30)
        finally:
            if rx.poll() is None:
                rx.kill()
    held, free = (int(v) for v in out.split())
    assert free == 50  # the control: every datagram from the other host arrived
    assert held == 0
