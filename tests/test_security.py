"""The live link under attack, on loopback: a forger process beside a running robot side and
operator side, each under the deployment's key. Every forged or replayed frame is refused and
counted by its reason; the robot stays in its workspace, within its speed and finger-force
limits, and the real operator keeps control throughout. Real processes, bounded in time; the
assertions are on the sides' own counters and records."""

from __future__ import annotations

import json
import secrets
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("zenoh")

from mmtele.analysis.timeseries import read_timeseries  # noqa: E402
from mmtele.channel.packets import KIND_COMMAND, KIND_PARAMS, CommandPacket, ParamPacket  # noqa: E402
from mmtele.runtime.auth import TAG_SIZE, Tagger, keygen, load_key  # noqa: E402
from mmtele.runtime.sides import warm_up  # noqa: E402
from mmtele.runtime.transport import ZenohLink  # noqa: E402
from mmtele.runtime.wire import decode, encode  # noqa: E402
from mmtele.scenario import load_scenario  # noqa: E402

EXE = [sys.executable, "-m", "mmtele.cli"]
LEAD = 8.0  # as tests/test_live.py: a side needs about 4.5 s to start here
N = 20  # frames of each forgery


def _port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _side(which: str, out: Path, duration: float, net: list[str], key: Path,
          start_at: float | None = None, extra: list[str] | None = None,
          ) -> subprocess.Popen[bytes]:
    at = [] if start_at is None else ["--start-at", repr(start_at)]
    return subprocess.Popen(EXE + [which, "--duration", str(duration), "--out", str(out),
                                   "--key-file", str(key), *at, *net, *(extra or []),
                                   *(["--no-report"] if which in ("robot", "robot") else [])],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT)


def _command(seq: float, stamp: float, p: tuple[float, float, float] = (0.45, 0.0, 0.35),
             v: tuple[float, float, float] = (0.0, 0.0, 0.0), w: float = 0.054) -> np.ndarray:
    row = np.zeros(int(CommandPacket.N_FIELDS))
    row[CommandPacket.SEQ], row[CommandPacket.STAMP] = seq, stamp
    row[CommandPacket.P:CommandPacket.P + 3] = p
    row[CommandPacket.V:CommandPacket.V + 3] = v
    row[CommandPacket.W] = w
    return row


def _params(seq: float, stamp: float, K: float = 8e4, m: float = 0.3) -> np.ndarray:
    row = np.zeros(int(ParamPacket.N_FIELDS))
    row[ParamPacket.SEQ], row[ParamPacket.STAMP] = seq, stamp
    row[ParamPacket.K], row[ParamPacket.B], row[ParamPacket.N_EXP] = K, 2e4, 1.5
    row[ParamPacket.W0] = 0.06
    row[ParamPacket.M:ParamPacket.M + 3] = m
    row[ParamPacket.STD_K:ParamPacket.STD_M + 1] = np.nan
    row[ParamPacket.FLAGS_FLEX] = row[ParamPacket.FLAGS_INERT] = -1.0
    return row


class Sniffer:
    """The forger's ears: the newest authentic frames of each kind it overhears."""

    def __init__(self) -> None:
        self.frames: dict[str, list[bytes]] = {"cmd": [], "params": []}

    def sink(self, name: str):  # type: ignore[no-untyped-def]
        def on(_arrival: float, data: bytes) -> None:
            if data[:2] == b"MM" and len(self.frames[name]) < 4000:
                self.frames[name].append(data)
        return on

    def newest(self, name: str) -> tuple[int, int]:
        """The session and sequence number of the newest frame heard on ``name``."""
        f = decode(self.frames[name][-1][:-TAG_SIZE])
        return f.session, f.seq


def test_forged_replayed_and_out_of_range_frames_are_refused(tmp_path: Path) -> None:
    sc = load_scenario("live")
    warm_up(sc)
    key_file = keygen(tmp_path / "link.key")
    key = Tagger(load_key(key_file))
    stranger = Tagger(secrets.token_bytes(32))
    robot_ep, op_ep = f"tcp/127.0.0.1:{_port()}", f"tcp/127.0.0.1:{_port()}"
    t0 = time.time() + LEAD
    duration = 120.0  # an upper bound: the test stops both sides once every attack is made
    robot_p = _side("robot", tmp_path / "s", duration, ["--listen", robot_ep], key_file, t0)
    op_p = _side("operator", tmp_path / "m", duration, ["--listen", op_ep, "--connect", robot_ep],
                   key_file, t0)
    second = None
    sniff = Sniffer()
    forger = ZenohLink("mmtele", send=["cmd", "params"], receive=["cmd", "params"],
                       connect=[robot_ep, op_ep],
                       sinks={"cmd": sniff.sink("cmd"), "params": sniff.sink("params")})
    try:
        # until the two sides drive (on a loaded machine they start late: wait for their
        # frames, not for a time)
        deadline = time.time() + 100.0
        while (len(sniff.frames["cmd"]) < 100 or len(sniff.frames["params"]) < 30) \
                and time.time() < deadline:
            time.sleep(0.05)
        assert len(sniff.frames["cmd"]) >= 100 and len(sniff.frames["params"]) >= 30, \
            "the forger hears both sides"
        # a second operator, while the first drives
        second = _side("operator", tmp_path / "m2", 2.0, ["--connect", robot_ep], key_file)
        sid, cmd_seq = sniff.newest("cmd")
        _, par_seq = sniff.newest("params")
        captured_cmd = sniff.frames["cmd"][-50:-50 + N]
        captured_par = sniff.frames["params"][-N - 5:-5]
        now = time.time()
        ahead = cmd_seq + 100_000  # ahead of the real operator: taken, it would lock it out
        cmd_attacks = {
            "unauthenticated": [encode(KIND_COMMAND, sid, _command(ahead + i, now))
                                for i in range(N)],
            "bad_mac": [stranger.seal(encode(KIND_COMMAND, sid, _command(ahead + i, now)))
                        for i in range(N)],
            "other_session": [key.seal(encode(KIND_COMMAND, secrets.randbits(64),
                                              _command(ahead + i, now))) for i in range(N)],
            "replay_in_session": captured_cmd,
            "future": [key.seal(encode(KIND_COMMAND, sid, _command(ahead + i, now + s)))
                       for s in (3.0, 1e12) for i in range(N)],
            "range": [key.seal(encode(KIND_COMMAND, sid, _command(ahead + i, now, p=p, v=v)))
                      for p, v in (((np.nan, 0.0, 0.35), (0.0, 0.0, 0.0)),
                                   ((1e6, 0.0, 0.35), (0.0, 0.0, 0.0)),
                                   ((0.45, 0.0, 0.35), (5.0, 0.0, 0.0)))  # 5 m/s
                      for i in range(N)],
        }
        par_attacks = {
            "replay_in_session": captured_par,
            "range": [key.seal(encode(KIND_PARAMS, sid, _params(par_seq + 100_000 + i, now, K=K,
                                                                m=m)))
                      for K, m in ((np.nan, 0.3), (1e9, 0.3), (8e4, 50.0)) for i in range(N)],
        }
        for frames in cmd_attacks.values():
            for f in frames:
                forger.put("cmd", f)
                time.sleep(0.002)
        for frames in par_attacks.values():
            for f in frames:
                forger.put("params", f)
                time.sleep(0.002)
        # the second operator starts, asks, is refused and ends while the first drives (on a
        # loaded machine its start alone may take many seconds: wait for it, not for a time)
        assert second.wait(timeout=110) == 3  # never got a session: it says so and fails
        assert robot_p.poll() is None and op_p.poll() is None
        time.sleep(1.0)
        for p in (op_p, robot_p):  # stopped as a user stops them: they write their files
            p.send_signal(signal.SIGINT)
        assert op_p.wait(timeout=60) == 0
        assert robot_p.wait(timeout=60) == 0
    finally:
        forger.close()
        for p in (robot_p, op_p, second):
            if p is not None and p.poll() is None:
                p.kill()
    s = json.loads((tmp_path / "s" / "robot.json").read_text())
    m = json.loads((tmp_path / "m" / "operator.json").read_text())
    m2 = json.loads((tmp_path / "m2" / "operator.json").read_text())
    rej = s["commands_rejected"]
    assert rej["unauthenticated"] >= N and rej["bad_mac"] >= N
    assert rej["other_session"] >= N and rej["future"] >= 2 * N and rej["range"] >= 3 * N
    assert rej["duplicate"] + rej["out_of_order"] >= N
    prej = m["params_rejected"]
    assert prej["range"] >= 3 * N and prej["duplicate"] + prej["out_of_order"] >= N
    # one operator: the second was refused, logged on both sides, and never drove
    assert s["link"]["handshake"].get("second_operator_refused", 0) >= 1
    assert any("second operator" in w for w in s["link"]["warnings"])
    assert m2["link"]["sessions_agreed"] == 0 and m2["commands_sent"] == 0
    assert any("another operator" in w for w in m2["link"]["warnings"])
    assert s["session"] == m["session"] != 0 and s["link"]["sessions_agreed"] == 1
    assert "taken_over" not in s["link"]["handshake"]
    # the real operator kept control: the robot followed its commands, in order, to the end
    rec, cols = read_timeseries(tmp_path / "s" / "robot.parquet")
    seq = rec[:, cols.index("seq_cmd_rx")]
    used = seq[np.isfinite(seq)]
    assert np.all(np.diff(used) >= 0) and used[-1] < ahead
    assert s["commands_accepted"] > 0.9 * m["commands_sent"]
    assert m["params_accepted"] > 0.9 * s["params_sent"]
    # and the robot never left its limits
    sf = sc.safety
    p = rec[:, [cols.index(f"p_ee_{a}_true") for a in "xyz"]]
    assert np.all((p >= np.array(sf.workspace_lo)) & (p <= np.array(sf.workspace_hi)))
    ref = rec[:, [cols.index(f"p_cmd_{a}_rx") for a in "xyz"]]
    speed = np.linalg.norm(np.diff(ref, axis=0), axis=1) / sc.dt
    assert np.nanmax(speed) <= sf.speed_max * (1 + 1e-9)
    assert np.nanmax(rec[:, cols.index("F1_true")]) <= sf.finger_force_max
    assert s["safety"]["reflex"] == "none"


def test_without_a_key_nothing_listens_beyond_loopback(tmp_path: Path) -> None:
    for which, net in (("robot", ["--listen", "tcp/0.0.0.0:7447"]),
                       ("operator", ["--connect", "tcp/192.0.2.1:7447"]),
                       ("relay", ["--listen", "tcp/[::]:7447"])):
        r = subprocess.run(EXE + [which, *net, "--duration", "1", "--out", str(tmp_path)],
                           capture_output=True, text=True, timeout=60)
        assert r.returncode == 2, (which, r.stderr)
        lines = r.stderr.strip().splitlines()
        assert len(lines) == 1 and "no key is set" in lines[0] and "Traceback" not in r.stderr
    key = keygen(tmp_path / "k")
    key.chmod(0o644)
    r = subprocess.run(EXE + ["robot", "--key-file", str(key), "--duration", "1"],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and "readable by others" in r.stderr
    r = subprocess.run(EXE + ["robot", "--key-file", str(tmp_path / "none"), "--duration", "1"],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and "not found" in r.stderr


def _certificates(d: Path) -> None:
    """A certificate authority and a certificate for each side, for localhost."""
    def run(*args: str) -> None:
        subprocess.run(["openssl", *args], cwd=d, check=True, capture_output=True, timeout=60)

    ec = ["-newkey", "ec", "-pkeyopt", "ec_paramgen_curve:P-256", "-nodes"]
    run("req", "-x509", *ec, "-days", "2", "-subj", "/CN=mmtele test CA", "-keyout", "ca.key",
        "-out", "ca.pem")
    for who in ("robot", "operator"):
        run("req", *ec, "-subj", f"/CN={who}", "-keyout", f"{who}.key", "-out", f"{who}.csr")
        (d / f"{who}.ext").write_text("subjectAltName=DNS:localhost,IP:127.0.0.1\n"
                                      "extendedKeyUsage=serverAuth,clientAuth\n")
        run("x509", "-req", "-in", f"{who}.csr", "-CA", "ca.pem", "-CAkey", "ca.key",
            "-CAcreateserial", "-days", "2", "-extfile", f"{who}.ext", "-out", f"{who}.pem")


@pytest.mark.skipif(subprocess.run(["which", "openssl"], capture_output=True).returncode != 0,
                    reason="needs the openssl command to make test certificates")
def test_frames_cross_tls_and_mutual_tls_refuses_a_peer_without_a_certificate(
        tmp_path: Path) -> None:
    from mmtele.runtime.transport import TlsFiles

    _certificates(tmp_path)
    ca = tmp_path / "ca.pem"
    robot = TlsFiles(ca, tmp_path / "robot.pem", tmp_path / "robot.key", mutual=True)
    with_cert = TlsFiles(ca, tmp_path / "operator.pem", tmp_path / "operator.key", mutual=True)
    without = TlsFiles(ca)
    heard = {}
    for name, tls in (("with a certificate", with_cert), ("without one", without)):
        ep = f"tls/localhost:{_port()}"
        got: list[bytes] = []
        server = ZenohLink("mmtele", send=["params"], receive=[], listen=[ep], tls=robot)
        client = ZenohLink("mmtele", send=[], receive=["params"], connect=[ep], tls=tls,
                           sinks={"params": lambda _t, data, got=got: got.append(data)})
        try:
            deadline = time.time() + 10.0
            while time.time() < deadline and not got:
                server.put("params", b"frame")
                time.sleep(0.05)
        finally:
            client.close()
            server.close()
        heard[name] = len(got)
    assert heard["with a certificate"] > 0 and heard["without one"] == 0


def test_an_operator_side_with_no_robot_side_says_so_and_fails(tmp_path: Path) -> None:
    key = keygen(tmp_path / "link.key")
    p = _side("operator", tmp_path / "m", 2.0, ["--connect", f"tcp/127.0.0.1:{_port()}"], key)
    out, _ = p.communicate(timeout=90)
    assert p.returncode == 3
    text = out.decode()
    assert "no robot side answers" in text and "Traceback" not in text
    m = json.loads((tmp_path / "m" / "operator.json").read_text())
    assert m["link"]["sessions_agreed"] == 0 and m["params_accepted"] == 0
    assert any("no robot side answers" in w for w in m["link"]["warnings"])
