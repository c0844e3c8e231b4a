"""Two hosts on one machine: the robot side, the relay and the operator side each in a network
namespace of its own, joined by veth pairs, over a real IP path that is not loopback, with the
link's key and mutual TLS (``make test-netns``; root only, skipped where namespaces cannot be
made); and the operator side's cable pulled, which blocks its link's sending thread but not its
clock. Only the addresses the test's own namespaces hold are used; nothing is timed by the wall
clock: what is asserted comes from the sides' own clocks and counters."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

pytest.importorskip("zenoh")

from journals import wait_for_rows  # noqa: E402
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
    robot_p, op_p = s["sides"]["robot"], s["sides"]["operator"]
    # the session was agreed across the pairs, and traffic went both ways
    assert op_p["link"]["sessions_agreed"] >= 1
    ticks = op_p["clock"]["ticks"]
    assert 0.9 * ticks <= op_p["commands_sent"] <= ticks
    assert robot_p["commands_accepted"] >= 0.8 * op_p["commands_sent"]
    assert op_p["params_accepted"] >= 0.8 * robot_p["params_sent"]
    rejected = dict(robot_p["commands_rejected"])
    assert sum(v for k, v in rejected.items() if k != "other_session") == 0
    # through the relay, with the key: it refused nothing, since nothing else spoke
    relay = json.loads((tmp_path / "relay.json").read_text())
    assert relay["keyed"] and relay["forward"]["refused_unauthentic"] == 0
    assert relay["forward"]["forwarded"] >= 0.8 * op_p["commands_sent"]
    # over the veth pairs, by the kernel's counters: at least a command frame per command
    sent = s["veth_bytes"]["operator"]["tx_bytes"]
    assert sent >= 60 * op_p["commands_sent"], s["veth_bytes"]
    assert s["veth_bytes"]["robot"]["tx_bytes"] >= 60 * robot_p["params_sent"]
    est = s["estimates"]
    assert abs(est["K"]["difference_pct"]) < 2.0 and abs(est["n"]["difference_pct"]) < 1.0, est
    assert abs(est["m_x"]["difference_pct"]) < 2.0, est
    # the certificates were the run's own, and the namespaces are gone with the test
    assert (tmp_path / "tls" / "ca.pem").is_file()
    import subprocess

    left = subprocess.run(["ip", "netns", "list"], capture_output=True, text=True).stdout
    assert not any(n in left for n in names), left
    for side in ("robot", "operator"):
        c = s["sides"][side]["clock"]
        print(f"{side}: CPU per tick p50 {c['cpu_cost']['p50_us']:.0f} p99 "
              f"{c['cpu_cost']['p99_us']:.0f} us; late p99 {c['lateness']['p99_us']:.0f} us")
    link = s["link"]
    print(f"command sent to use p50 {link['commands']['sent_to_use_p50_ms']:.2f} ms (relay "
          f"10 ms each way); bytes on the operator's pair {s['veth_bytes']['operator']}")


CUT = 12.0
"""Seconds the operator side's cable is out [s]: longer than Zenoh's lease (10 s), so the
session ends while it is out."""


def test_a_pulled_cable_blocks_the_link_not_the_operator_sides_clock(tmp_path: Path) -> None:
    # the low-latency transport writes to the socket in the sender's thread; with the cable out
    # the socket's buffer fills and that write waits until the session ends. It must wait in the
    # link's sending thread, while the operator side's loop keeps its clock and fades the force
    import shutil
    import threading
    import time

    if shutil.which("openssl") is None:
        pytest.skip("needs the openssl command to make the run's certificates")
    from mmtele.runtime.commands import teleop

    done: dict[str, object] = {}

    def run() -> None:
        try:
            done["summary"] = teleop("live", [], 20.0, 0.02, tmp_path, report=False,
                                     hosts=hosts)
        except BaseException as exc:  # noqa: BLE001 - re-raised below, on the test's thread
            done["error"] = exc

    with netns.Hosts() as hosts:
        t = threading.Thread(target=run)
        t.start()
        # pulled once the operator side has run 3 s by its own clock (its journal says so)
        wait_for_rows(tmp_path / "operator.rows", 3000)
        hosts.cut("operator")
        time.sleep(CUT)
        hosts.cut("operator", up=True)
        t.join(timeout=300)
    assert "error" not in done, done.get("error")
    m = json.loads((tmp_path / "operator.json").read_text())
    sender, clock = m["link"]["senders"][0], m["clock"]
    why = (sender, clock["lateness"], clock["restarts_after_stall"], m["link_loss"])
    # the link did block, and the loop did not wait for it: by the ring's own counters, the
    # loop wrote over a thousand frames (a thousand of its ticks) that the blocked sender never
    # took, and they were dropped from the ring, not queued (the test proves nothing otherwise)
    assert sender["frames_lost_unsent"] > 1000, why
    # and the loop ran every one of its ticks to the end, by its own clock's count
    assert clock["ticks"] == 20000, why
    # and faded the force to zero within 100 of its ticks of finding the link lost
    # (the loss the cut made is the longest: a short one, such as a late first packet, may
    # come back before its fade ends and is counted apart)
    loss = m["link_loss"]
    assert loss["losses_detected"] >= 1, why
    lasted = [r - d for d, r in zip(loss["detected_s"], loss["recovered_s"], strict=False)]
    cut = max(range(len(lasted)), key=lasted.__getitem__) if lasted else 0
    assert not lasted or lasted[cut] > 0.5 * CUT, why
    faded = loss["fade_after_detection_ticks"][cut]
    assert faded is not None and faded <= 100, why
    print(f"longest send {sender['longest_send_s']:.1f} s, {sender['frames_lost_unsent']} "
          f"frames not sent; the loop's latest tick {clock['lateness']['max_us'] / 1e3:.1f} ms "
          f"late; faded in {faded} ticks ({loss['losses_detected']} losses detected)")
