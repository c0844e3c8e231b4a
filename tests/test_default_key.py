"""The link is authenticated by default: without ``--key-file`` a side uses its user's own key,
created on first use, readable by that user only. Two sides of one user agree; a process under
another key (another user's) cannot take the robot, not even with ``--take-over``; without any
key (``--no-key``) there is no take-over."""

from __future__ import annotations

import json
import os
import signal
import socket
import stat
import subprocess
import sys
import time
from pathlib import Path

import pytest

from mmtele.runtime.auth import load_key, user_key, user_key_file

EXE = [sys.executable, "-m", "mmtele.cli"]


def test_the_users_key_is_made_once_private_and_shared_by_racing_sides(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("XDG_CONFIG_HOME", str(tmp_path / "cfg"))
    code = "from mmtele.runtime.auth import user_key; k, _, c = user_key(); print(k.hex(), c)"
    procs = [subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
             for _ in range(4)]  # four sides starting at once: one key
    outs = [p.communicate(timeout=60)[0].split() for p in procs]
    assert len({k for k, _ in outs}) == 1 and [c for _, c in outs].count("True") == 1
    path = user_key_file()
    assert path == tmp_path / "cfg" / "mmtele" / "link.key"
    assert stat.S_IMODE(path.stat().st_mode) == 0o600
    assert stat.S_IMODE(path.parent.stat().st_mode) == 0o700
    key, _, created = user_key()
    assert key.hex() == outs[0][0] and not created and load_key(path) == key
    assert not list(path.parent.glob(".*.tmp"))  # nothing left behind


@pytest.mark.parametrize(("args", "says"), [
    (["operator", "--no-key", "--take-over"], "--take-over needs a key"),
    (["robot", "--no-key", "--key-file", "k"], "--key-file and --no-key"),
])
def test_a_take_over_without_a_key_is_refused_in_one_line(tmp_path: Path, args: list[str],
                                                         says: str) -> None:
    r = subprocess.run([*EXE, *args, "--duration", "1", "--out", str(tmp_path)],
                       capture_output=True, text=True, timeout=60)
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 2 and len(lines) == 1 and says in lines[0], r.stderr


def _port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _side(which: str, out: Path, cfg: Path, net: list[str], start_at: float | None,
          extra: list[str] | None = None, duration: float = 12.0) -> subprocess.Popen[str]:
    at = [] if start_at is None else ["--start-at", repr(start_at)]
    return subprocess.Popen(
        [*EXE, which, "--duration", str(duration), "--out", str(out), *at, *net, *(extra or []),
         *(["--no-report"] if which == "robot" else [])],
        env={**os.environ, "XDG_CONFIG_HOME": str(cfg)}, stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE, text=True)


def test_another_users_process_cannot_take_the_robot(tmp_path: Path) -> None:
    pytest.importorskip("zenoh")
    from journals import wait_for_rows
    from mmtele.runtime.sides import warm_up
    from mmtele.scenario import load_scenario

    warm_up(load_scenario("live"))  # compiled once, before three processes start at once

    where = f"tcp/127.0.0.1:{_port()}"
    ep, listen = ["--connect", where], ["--listen", where]
    mine, theirs = tmp_path / "mine", tmp_path / "theirs"
    t0 = time.time() + 8.0
    # the robot side and its operator run until the test stops them: on a loaded machine the
    # intruder may take many seconds to start, and it must find them still running
    robot = _side("robot", tmp_path / "s", mine, listen, t0, duration=300.0)
    operator = _side("operator", tmp_path / "m", mine, ep, t0, duration=300.0)
    intruder = None
    try:
        wait_for_rows(tmp_path / "m" / "operator.rows", 2000)  # the operator drives
        intruder = _side("operator", tmp_path / "x", theirs, ep, None, ["--take-over"],
                         duration=4.0)
        _, err = intruder.communicate(timeout=120)
        assert intruder.returncode == 3, err  # never got a session
        assert robot.poll() is None and operator.poll() is None  # both ran throughout
        for p in (operator, robot):  # stopped as a user stops them: they write their files
            p.send_signal(signal.SIGINT)
        assert operator.wait(timeout=60) == 0 and robot.wait(timeout=60) == 0
    finally:
        for p in (robot, operator, intruder):
            if p is not None and p.poll() is None:
                p.kill()
    s = json.loads((tmp_path / "s" / "robot.json").read_text())
    m = json.loads((tmp_path / "m" / "operator.json").read_text())
    x = json.loads((tmp_path / "x" / "operator.json").read_text())
    assert s["link"]["keyed"] and s["link"]["sessions_agreed"] == 1  # one operator, keyed
    assert "taken_over" not in s["link"]["handshake"]
    assert s["commands_rejected"]["bad_mac"] > 0  # the intruder's HELLOs, refused by their tag
    assert x["commands_sent"] == 0 and x["link"]["sessions_agreed"] == 0
    assert m["link"]["sessions_agreed"] == 1 and s["commands_accepted"] > 0.9 * m["commands_sent"]
