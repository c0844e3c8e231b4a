"""Two hosts on one machine: the robot side, the relay and the operator side each in a network
namespace of its own, joined by veth pairs, over a real IP path that is not loopback, with the
link's key and mutual TLS (``make test-netns``; root only, skipped where namespaces cannot be
made). Only the addresses the test's own namespaces hold are used; nothing timed is asserted."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

pytest.importorskip("zenoh")

from mmtele.runtime import netns  # noqa: E402

WHY = netns.available()
pytestmark = [pytest.mark.netns, pytest.mark.skipif(WHY is not None, reason=str(WHY))]


def test_two_hosts_over_tls_through_the_relay_estimate_as_one_process_does(
        tmp_path: Path) -> None:
    import shutil

    if shutil.which("openssl") is None:
        pytest.skip("needs the openssl command to make the run's certificates")
    from mmtele.runtime.commands import teleop

    with netns.Hosts() as hosts:
        s = teleop("live", [], 10.0, 0.02, tmp_path, report=False, hosts=hosts)
        names = list(hosts.names.values())
    slave, master = s["sides"]["slave"], s["sides"]["master"]
    # the session was agreed across the pairs, and traffic went both ways
    assert master["link"]["sessions_agreed"] >= 1
    ticks = master["clock"]["ticks"]
    assert 0.9 * ticks <= master["commands_sent"] <= ticks
    assert slave["commands_accepted"] >= 0.8 * master["commands_sent"]
    assert master["params_accepted"] >= 0.8 * slave["params_sent"]
    rejected = dict(slave["commands_rejected"])
    assert sum(v for k, v in rejected.items() if k != "other_session") == 0
    # through the relay, with the key: it refused nothing, since nothing else spoke
    relay = json.loads((tmp_path / "relay.json").read_text())
    assert relay["keyed"] and relay["forward"]["refused_unauthentic"] == 0
    assert relay["forward"]["forwarded"] >= 0.8 * master["commands_sent"]
    # over the veth pairs, by the kernel's counters: at least a command frame per command
    sent = s["veth_bytes"]["master"]["tx_bytes"]
    assert sent >= 60 * master["commands_sent"], s["veth_bytes"]
    assert s["veth_bytes"]["slave"]["tx_bytes"] >= 60 * slave["params_sent"]
    est = s["estimates"]
    assert abs(est["K"]["difference_pct"]) < 2.0 and abs(est["n"]["difference_pct"]) < 1.0, est
    assert abs(est["m_x"]["difference_pct"]) < 2.0, est
    # the certificates were the run's own, and the namespaces are gone with the test
    assert (tmp_path / "tls" / "ca.pem").is_file()
    import subprocess

    left = subprocess.run(["ip", "netns", "list"], capture_output=True, text=True).stdout
    assert not any(n in left for n in names), left
    for side in ("slave", "master"):
        c = s["sides"][side]["clock"]
        print(f"{side}: CPU per tick p50 {c['cpu_cost']['p50_us']:.0f} p99 "
              f"{c['cpu_cost']['p99_us']:.0f} us; late p99 {c['lateness']['p99_us']:.0f} us")
    link = s["link"]
    print(f"command sent to use p50 {link['commands']['sent_to_use_p50_ms']:.2f} ms (relay "
          f"10 ms each way); bytes on the operator's pair {s['veth_bytes']['master']}")
