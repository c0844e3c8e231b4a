"""The Foxglove live view speaks the Foxglove WebSocket protocol on localhost: a client (a bare
socket here, doing the handshake by hand) is told the topic, subscribes, and receives the JSON
the side publishes."""

from __future__ import annotations

import base64
import json
import os
import socket
import struct
import time

import pytest

pytest.importorskip("foxglove")

from mmtele.runtime.liveview import OPERATOR_SCHEMA, LiveView  # noqa: E402


def _recv_frames(sock: socket.socket, buf: bytes, wait: float) -> tuple[list[tuple[int, bytes]],
                                                                      bytes]:
    end = time.time() + wait
    sock.settimeout(0.1)
    while time.time() < end:
        try:
            data = sock.recv(65536)
        except TimeoutError:
            continue
        if not data:
            break
        buf += data
    frames = []
    while len(buf) >= 2:
        op, n = buf[0] & 0x0F, buf[1] & 0x7F
        off = 2
        if n == 126:
            n, off = struct.unpack(">H", buf[2:4])[0], 4
        elif n == 127:
            n, off = struct.unpack(">Q", buf[2:10])[0], 10
        if len(buf) < off + n:
            break
        frames.append((op, buf[off:off + n]))
        buf = buf[off + n:]
    return frames, buf


def _send_text(sock: socket.socket, text: str) -> None:
    payload = text.encode()
    mask = os.urandom(4)
    head = bytes([0x81, 0x80 | 126]) + struct.pack(">H", len(payload)) if len(payload) > 125 \
        else bytes([0x81, 0x80 | len(payload)])
    sock.sendall(head + mask + bytes(b ^ mask[i % 4] for i, b in enumerate(payload)))


def test_a_client_sees_the_topic_and_receives_what_is_published() -> None:
    view = LiveView("/mmtele/operator", OPERATOR_SCHEMA, port=0, rate=50.0)
    try:
        assert view.due(0) and not view.due(1) and view.due(20)
        sock = socket.create_connection(("127.0.0.1", view.port), timeout=5)
        key = base64.b64encode(os.urandom(16)).decode()
        sock.sendall((f"GET / HTTP/1.1\r\nHost: 127.0.0.1\r\nUpgrade: websocket\r\n"
                      f"Connection: Upgrade\r\nSec-WebSocket-Key: {key}\r\n"
                      "Sec-WebSocket-Version: 13\r\nSec-WebSocket-Protocol: foxglove.sdk.v1"
                      "\r\n\r\n").encode())
        buf = b""
        while b"\r\n\r\n" not in buf:
            buf += sock.recv(4096)
        head, _, buf = buf.partition(b"\r\n\r\n")
        assert head.startswith(b"HTTP/1.1 101")
        frames, buf = _recv_frames(sock, buf, 0.5)
        texts = [json.loads(p) for op, p in frames if op == 1]
        adv = next(t for t in texts if t["op"] == "advertise")
        channel = next(c for c in adv["channels"] if c["topic"] == "/mmtele/operator")
        assert channel["encoding"] == "json"
        _send_text(sock, json.dumps({"op": "subscribe", "subscriptions": [
            {"id": 7, "channelId": channel["id"]}]}))
        time.sleep(0.3)
        view.publish({"t": 1.5, "finger_force_N": 3.25, "fade": 1.0, "K": float("nan")})
        frames, _ = _recv_frames(sock, buf, 1.0)
        binary = [p for op, p in frames if op == 2 and p[0] == 1]  # opcode 1: message data
        assert binary
        sub_id, = struct.unpack("<I", binary[0][1:5])
        assert sub_id == 7
        msg = json.loads(binary[0][13:])
        assert msg == {"t": 1.5, "finger_force_N": 3.25, "fade": 1.0, "K": None}
        sock.close()
    finally:
        view.close()
