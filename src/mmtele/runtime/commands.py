"""``mmtele robot``, ``mmtele operator``, ``mmtele relay`` and ``mmtele teleop``: the live runtime's
shell (processes, signals, files). The blocks they run are in :mod:`mmtele.runtime.sides`."""

from __future__ import annotations

import json
import os
import resource
import signal
import socket
import subprocess
import sys
import time
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from mmtele.backends.registry import load, robot_kind
from mmtele.errors import LogFileError, MmteleError
from mmtele.extras import require_backend
from mmtele.runtime.auth import (
    ExposedError,
    Tagger,
    deny_beyond_loopback,
    keygen,
    load_key,
    user_key,
)
from mmtele.runtime.transport import LOWLATENCY, TlsFiles

DEFAULT_SCENARIO = "live"
DEFAULT_ENDPOINT = "tcp/127.0.0.1:7447"


def _stop_flag() -> Any:
    stopped = [False]

    def on_signal(_sig: int, _frame: Any) -> None:
        stopped[0] = True
    signal.signal(signal.SIGTERM, on_signal)
    signal.signal(signal.SIGINT, on_signal)
    return lambda: stopped[0]


def _write_json(path: Path, data: dict[str, Any]) -> None:
    tmp = path.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(data, indent=2, default=float) + "\n", encoding="utf-8")
    tmp.replace(path)


def pin_to(cpus: list[int] | None) -> list[int]:
    """Run this thread (and the threads it starts from now on) on ``cpus`` only; returns the
    CPUs it may run on. A live side's tick costs less when nothing else shares its core's
    caches: on two cores, with the robot side's loop alone on one and every other thread on the
    other, its loop thread's CPU per tick fell by a third against the processes left free."""
    if cpus:
        try:
            os.sched_setaffinity(0, set(cpus))
        except (OSError, ValueError) as exc:
            raise MmteleError(f"--cpu {cpus}: {exc}") from None
    return sorted(os.sched_getaffinity(0))


@dataclass(frozen=True)
class Net:
    """A process's link: its Zenoh key prefix and endpoints, the key file (None: no key,
    loopback only), Zenoh's TLS, and for an operator side whether it takes the robot over from
    another operator."""

    prefix: str = "mmtele"
    listen: tuple[str, ...] = ()
    connect: tuple[str, ...] = ()
    key_file: Path | None = None
    tls: TlsFiles | None = None
    take_over: bool = False
    lowlatency: bool = LOWLATENCY  # Zenoh's low-latency transport (every peer must agree)
    no_key: bool = False  # --no-key: integrity tags only, loopback only, no take-over

    def tagger(self, listen: list[str], connect: list[str], who: str) -> Tagger:
        """The tagger of this link's key, once the endpoints are allowed: ``--key-file``'s key
        anywhere; the user's own key (:func:`~mmtele.runtime.auth.user_key`) or none
        (``--no-key``) on loopback only. ``who`` names the process in the line that says which
        key it uses."""
        if self.key_file is not None and self.no_key:
            raise MmteleError("--key-file and --no-key: give one of them")
        deny_beyond_loopback(listen, connect, self.key_file is not None)
        if self.no_key and self.take_over:
            raise ExposedError("--take-over needs a key: without one any local process could "
                               "take the robot the same way; drop --no-key")
        if self.key_file is not None:
            key: bytes | None = load_key(self.key_file)
        elif self.no_key:
            key = None
            say(f"{who}: --no-key: the frames carry integrity tags only, and any local process "
                "could send them; loopback only")
        else:
            key, path, created = user_key()
            say(f"{who}: the link is authenticated under your own key {path}"
                f"{' (created now)' if created else ''}; a side run by another user cannot "
                "join it")
        if self.tls is not None:
            self.tls.check()
        return Tagger(key)


NO_PEER = 3
"""A side's exit status when its peer never appeared (no session was agreed)."""


def _side_of(which: str, sc: Any, n: int, foxglove: int | None) -> tuple[Any, Any]:
    """The live side (``robot`` or ``operator``) for ``n`` ticks of ``sc``, with its Foxglove
    view on port ``foxglove`` (None: none) and, with ``ros2.publish``, its record on the bag's
    topics (for RViz, PlotJuggler and Foxglove)."""
    from mmtele.record import COLUMNS
    from mmtele.runtime.sides import LiveOperatorSide, LiveRobotSide

    view = None
    if foxglove is not None:
        from mmtele.runtime.liveview import OPERATOR_SCHEMA, ROBOT_SCHEMA, LiveView

        view = (LiveView("/mmtele/operator", OPERATOR_SCHEMA, foxglove, tick=sc.dt)
                if which == "operator" else
                LiveView("/mmtele/robot", ROBOT_SCHEMA, foxglove, tick=sc.dt))
        print(f"live view: ws://127.0.0.1:{view.port}", flush=True)
    side = (LiveOperatorSide if which == "operator" else LiveRobotSide)(sc, n, view)
    if sc.ros2.publish:
        from mmtele.ros2.domain import participant
        from mmtele.ros2.publisher import RecordPublisher

        side.ros2 = RecordPublisher(participant(sc.ros2.domain_id, sc.ros2.interface),
                                    which, tuple(COLUMNS), sc.ros2.rate, sc.dt)
    return side, view


def _process_summary(clock: Any, cpu0: float, on_cpus: dict[str, list[int]]) -> dict[str, Any]:
    """What the side's process spent: its clock's figures, every thread's CPU time per tick
    [us] over the whole run (the loop, Zenoh's, the sender), its peak resident memory [MB],
    its CPUs, and when it started."""
    return {"clock": clock.stats(),
            "process_cpu_per_tick_us": (time.process_time() - cpu0) / max(clock.n, 1) * 1e6,
            "peak_rss_MB": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,
            "cpus": on_cpus, "host_pauses_before_start": clock.pauses,
            "started_unix_s": clock.started_unix}


def _robot_side_report(out: Path, scenario: str, overrides: list[str], ran_s: float) -> None:
    """The robot side's own report of its record; the run is on disk whatever happens here, so a
    failure only says why there is no report."""
    try:
        robot_report(out / ROBOT_REPORT, out / "robot.parquet", scenario, overrides, ran_s)
    except (MmteleError, OSError) as exc:
        print(f"mmtele robot: no report: {' '.join(str(exc).split())}", file=sys.stderr,
              flush=True)


def run_side_process(which: str, scenario: str, overrides: list[str], duration: float,
                     net: Net, out: Path, start_at: float | None = None,
                     foxglove: int | None = None, cpus: list[int] | None = None,
                     io_cpus: list[int] | None = None, report: bool = True) -> int:
    """One side until ``duration`` [s] has run or a signal stops it, on the link ``net``;
    writes ``out/<side>.*``, and for the robot side with ``report`` its own report in
    ``out/robot-report/`` (:func:`robot_report`). ``cpus``: the CPUs of the side's loop (of
    the whole process, without ``io_cpus``); ``io_cpus``: those of its other threads (the
    link's). Returns 0, or ``NO_PEER`` if the peer never appeared."""
    from mmtele.analysis.timeseries import Journal, journal_to_parquet
    from mmtele.record import COLUMNS
    from mmtele.runtime.handshake import OperatorGuard, RobotGuard
    from mmtele.runtime.sides import run_side, warm_up
    from mmtele.runtime.transport import ZenohLink
    from mmtele.scenario import load_scenario

    security, prefix, listen, connect = net, net.prefix, list(net.listen), list(net.connect)
    on_cpus = {"io": pin_to(io_cpus or cpus)}
    if not listen and not connect:  # on one machine with no endpoints given: the robot side
        # listens, the operator side connects (scouting is off, so nothing else finds them)
        (listen if which == "robot" else connect).append(DEFAULT_ENDPOINT)
    sc = load_scenario(scenario, overrides)
    require_backend(sc)
    if which == "robot":
        refuse_object_changes(sc)
    # before anything starts: which key, and the endpoints it allows
    tagger = security.tagger(listen, connect, "robot side" if which == "robot" else "operator side")
    n = int(round(duration / sc.dt))
    warm_up(sc)  # load the compiled steps before the clock runs
    side, view = _side_of(which, sc, n, foxglove)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise LogFileError(f"cannot create {str(out)!r}: {exc.strerror}") from None
    stop = _stop_flag()
    name = which
    import yaml

    journal = Journal(out / f"{name}.rows", tuple(COLUMNS),  # readable if the process is killed
                      {"mmtele_scenario": yaml.safe_dump(sc.model_dump(mode="json"),
                                                         sort_keys=False)})
    guard = (OperatorGuard(side, tagger, lambda _b: None, sc.link_timeout,
                           take_over=security.take_over) if which == "operator" else
             RobotGuard(side, tagger, lambda _b: None, sc.link_timeout))
    link = ZenohLink(prefix, send=[side.send], receive=[side.receive], listen=listen,
                     connect=connect, sinks={side.receive: guard.on_frame}, tls=security.tls,
                     lowlatency=security.lowlatency)
    guard.put = link.pubs[side.send].put
    # neither side sends frames before its loop starts: silence counts from a second after
    guard.quiet_until = (start_at if start_at is not None else time.time()) + 1.0
    guard.start()
    cpu0 = time.process_time()
    try:
        clock = run_side(side, link, n, stop, start_at, journal,
                         loop_cpus=cpus if io_cpus else None, send=guard.send)
        on_cpus["loop"] = sorted(os.sched_getaffinity(0))
    finally:
        guard.close()
        link.close()
        journal.close()
        if view is not None:
            view.close()
    journal_to_parquet(out / f"{name}.rows", out / f"{name}.parquet")
    _write_json(out / f"{name}.json", {**side.summary(),
                                       "link": {**guard.summary(), **link.summary()},
                                       **_process_summary(clock, cpu0, on_cpus),
                                       "scenario": sc.name, "prefix": prefix,
                                       "listen": listen, "connect": connect})
    if report and which == "robot" and guard.sessions and clock.n >= 2:
        _robot_side_report(out, scenario, overrides, clock.n * sc.dt)
    if guard.sessions == 0:
        peer = "robot" if which == "operator" else "operator"
        why = (guard.refusal() if isinstance(guard, OperatorGuard)
               and guard.refused_by is not None else f"no {peer} side was ever reached")
        print(f"mmtele {name}: {why}; see {out / (name + '.json')}", file=sys.stderr, flush=True)
        return NO_PEER
    return 0


def refuse_object_changes(sc: Any) -> None:
    """A live robot side keeps the object it starts with: a scenario whose simulated object
    changes during the run (``object.changes``) is refused in one line rather than run with its
    first object only."""
    if sc.object.changes:
        at = ", ".join(f"{c.at:g} s" for c in sc.object.changes)
        raise MmteleError(f"scenario {sc.name}: object.changes (at {at}) is simulation only; a "
                          "live robot side keeps its first object. Run it with mmtele run, or "
                          "drop the changes with --set 'object.changes=[]'")


def say(msg: str) -> None:
    """A progress line on stderr, so that a long wait is never silent."""
    print(f"mmtele: {msg}", file=sys.stderr, flush=True)


def _last_line(log: Path) -> str:
    """The last line of a side's log that says something (its one-line error), or a note."""
    try:
        lines = [ln.strip() for ln in log.read_text(errors="replace").splitlines() if ln.strip()]
    except OSError:
        return "no log"
    return lines[-1][:300] if lines else "nothing logged"


def run_relay_process(net: Net, duration: float, link_spec: str, out: Path | None,
                      cpus: list[int] | None = None) -> int:
    from mmtele.runtime.relay import run_relay
    from mmtele.runtime.transport import ZenohLink
    from mmtele.scenario import LinkConfig, load_scenario, set_override
    from mmtele.simulation.builder import _link_params

    pin_to(cpus)
    security, prefix, listen, connect = net, net.prefix, list(net.listen), list(net.connect)
    tagger = security.tagger(listen, connect, "relay")
    spec = set_override({}, f"link={link_spec}")["link"]
    try:
        lc = LinkConfig.model_validate(spec)
    except Exception as exc:
        raise MmteleError(f"relay --link {link_spec!r}: {exc}") from None
    sc = load_scenario(DEFAULT_SCENARIO)
    lp = _link_params(sc, lc)
    stop = _stop_flag()
    link = ZenohLink(prefix, send=["robot/cmd", "op/params"], receive=["op/cmd", "robot/params"],
                     listen=listen, connect=connect, tls=security.tls,
                     lowlatency=security.lowlatency)
    try:
        report = run_relay(link, lp, lp, int(round(duration / 1e-3)), stop=stop,
                           tagger=tagger if tagger.keyed else None)
    finally:
        link.close()
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        _write_json(out / "relay.json", {**report, "link": spec})
    return 0


def cut_scenario(scenario: str, overrides: list[str], ran_s: float) -> Any:
    """The scenario a live run of ``ran_s`` [s] ran, for its report: its protocol cut there (a
    run shorter than the protocol is meant, so the warning that says so is not shown)."""
    from mmtele.scenario import load_scenario

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        return load_scenario(scenario, [*overrides, f"duration={ran_s}"])


ROBOT_REPORT = "robot-report"
"""The robot side's own report, beside its record (``mmtele robot``; not under ``teleop``,
whose report has both sides)."""


def robot_report(folder: Path, record: Path, scenario: str, overrides: list[str],
                 ran_s: float) -> None:
    """The report of a robot side's own record ``record`` (Parquet) in ``folder``: its estimates
    against its own measurements, as for a recording (a rig has no truth), under the scenario
    cut to the ``ran_s`` [s] the side ran."""
    from mmtele.analysis.claims import conclude
    from mmtele.analysis.source import ParquetSource
    from mmtele.analysis.summary import compute_metrics
    from mmtele.analysis.timeseries import write_metrics, write_scenario
    from mmtele.runs import write_report

    sc = cut_scenario(scenario, overrides, ran_s)
    folder.mkdir(parents=True, exist_ok=True)
    src = ParquetSource(record)
    metrics = conclude(sc, compute_metrics(src, None, sc))
    write_scenario(folder / "scenario.yaml", sc)
    write_metrics(folder / "metrics.json", metrics)
    write_report(folder, src, None, sc, metrics)


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _network_plan(endpoint: str, out: Path, hosts: Any) -> tuple[
        dict[str, list[str]], dict[str, list[str]], list[str], dict[str, list[str]]]:
    """Each process's command prefix (its namespace, with ``hosts``), its TLS options, the
    relay's listening endpoints and each side's connecting one: all on ``endpoint`` on this
    machine, or, with ``hosts``, over the veth pairs with mutual TLS on certificates made for
    the run in ``out/tls``."""
    wrap: dict[str, list[str]] = {"robot": [], "operator": [], "relay": []}
    tls: dict[str, list[str]] = {"robot": [], "operator": [], "relay": []}
    if hosts is None:
        return wrap, tls, ["--listen", endpoint], {"robot": ["--connect", endpoint],
                                                   "operator": ["--connect", endpoint]}
    from mmtele.runtime.netns import certificates

    certs = certificates(out / "tls", hosts)
    for role in wrap:
        wrap[role] = hosts.wrap(role)
        cert, pem_key = certs[role]
        tls[role] = ["--tls-ca", str(out / "tls" / "ca.pem"), "--tls-cert", str(cert),
                     "--tls-key", str(pem_key), "--mtls"]
    ep = {r: f"tls/{hosts.address[f'relay_{r}']}:7447" for r in ("operator", "robot")}
    return (wrap, tls, ["--listen", ep["operator"], "--listen", ep["robot"]],
            {r: ["--connect", ep[r]] for r in ("operator", "robot")})


def _cpu_plan(pin: bool) -> dict[str, list[str]]:
    """Each process's CPU options: with ``pin`` and two CPUs or more, the robot side's loop
    alone on the last and every other thread on the first."""
    mine = sorted(os.sched_getaffinity(0))
    if not pin or len(mine) < 2:
        return {"robot": [], "operator": [], "relay": []}
    first, last = str(mine[0]), str(mine[-1])
    return {"robot": ["--cpu", last, "--io-cpu", first], "operator": ["--cpu", first],
            "relay": ["--cpu", first]}


def _claim_folder(out: Path, sc: Any, force: bool, two_hosts: bool) -> Any:
    """The teleop run's folder (:func:`mmtele.runfolder.claim`: one run's, or refused), with
    every file the run may write in its manifest."""
    from mmtele.runfolder import claim

    folder = claim(out, "teleop", sc.name, sc.seed, force)
    if two_hosts:
        folder.add("tls/")
    folder.add("link.key", "relay.log", "relay.json", "robot.log", "operator.log", "bag/",
               *(f"{w}.{ext}" for w in ("robot", "operator") for ext in
                 ("rows", "rows.json", "parquet", "json")),
               "timeseries.parquet", "scenario.yaml", "metrics.json", "report.html",
               "inertial_force_x.png",
               "inertial_force_y.png", "inertial_force_z.png", "flexible_force.png",
               "parameters.png", "spectra.png", "rendered.png")
    folder.write()
    return folder


def _refuse_a_failed_process(names: list[str], procs: list[subprocess.Popen[bytes]],
                             folder: Any, out: Path) -> None:
    """Each process that exited neither cleanly nor on the relay's SIGTERM, in one error with
    the last line of its log; the folder marked incomplete first."""
    failed = [(name, p.returncode) for name, p in zip(names, procs, strict=False)
              if p.returncode not in (0, -signal.SIGTERM)]
    if failed:
        folder.finish("incomplete")
        said = "; ".join(f"{name} exited {code}: {_last_line(out / f'{name}.log')}"
                         for name, code in failed)
        raise MmteleError(f"{said} (logs in {str(out)!r})")


def _side_links(relayed: bool, endpoint: str,
                side_connect: dict[str, list[str]]) -> dict[str, tuple[str, list[str]]]:
    """Each side's key prefix and its link's options: through the relay, each connects to it
    under a prefix of its own; without it, the robot side listens and the operator side
    connects on ``endpoint``."""
    if relayed:
        return {"robot": ("mmtele/robot", side_connect["robot"]),
                "operator": ("mmtele/op", side_connect["operator"])}
    return {"robot": ("mmtele", ["--listen", endpoint]),
            "operator": ("mmtele", ["--connect", endpoint])}


def teleop(scenario: str, overrides: list[str], duration: float, rtt: float | None,
           out: Path, report: bool = True, foxglove: int | None = None,
           pin: bool = True, force: bool = False, hosts: Any = None) -> dict[str, Any]:
    """Start the robot side, the relay (when ``rtt`` is given, in seconds) and the operator side
    on this machine, let them run ``duration`` [s], and write the run folder. With ``pin`` and
    two CPUs or more, the robot side's loop runs alone on one and every other thread (the
    operator side, the relay, the link's threads) on another (:func:`pin_to`). With ``hosts``
    (:class:`~mmtele.runtime.netns.Hosts`, entered) each process runs in its own network
    namespace and they talk through the relay over the veth pairs, with mutual TLS on
    certificates made for the run (``tls/`` in the folder) besides the key."""
    from mmtele.runtime.sides import warm_up
    from mmtele.scenario import load_scenario

    sc = load_scenario(scenario, overrides)
    require_backend(sc)
    refuse_object_changes(sc)
    if hosts is not None and rtt is None:
        raise MmteleError("the two-host run goes through the relay: give a round trip (--rtt)")
    folder = _claim_folder(out, sc, force, hosts is not None)
    warm_up(sc)  # compile once here, not in each process
    port = _free_port()
    endpoint = f"tcp/127.0.0.1:{port}"
    exe = [sys.executable, "-m", "mmtele.cli"]
    wrap, tls, relay_listen, side_connect = _network_plan(endpoint, out, hosts)
    cpu = _cpu_plan(pin)
    out.mkdir(parents=True, exist_ok=True)
    key = keygen(out / "link.key", force=True)  # this run's own key, for all three processes
    common = ["--duration", str(duration), "--out", str(out)] + sum(
        (["--set", o] for o in overrides), [])
    procs: list[subprocess.Popen[bytes]] = []
    logs = {}
    try:
        if rtt is not None:
            logs["relay"] = (out / "relay.log").open("wb")
            args = ["relay", "--prefix", "mmtele", *relay_listen, "--duration",
                    str(duration + 30.0), "--link", f"{{delay: {rtt / 2.0} s}}", "--out",
                    str(out), "--key-file", str(key), *tls["relay"], *cpu["relay"]]
            procs.append(subprocess.Popen(wrap["relay"] + exe + args, stdout=logs["relay"],
                                          stderr=subprocess.STDOUT))
        # both clocks start together, after their warm-up: a side takes 6-8 s to import, load
        # its compiled code and open its link when three processes start at once on two cores,
        # and about 2 s more in a namespace of its own over TLS (measured by the time its first
        # frame arrived); one that is late starts its clock late and agrees its session later
        lead = 8.0 if hosts is None else 12.0
        start_at = time.time() + lead
        relay = f"the relay ({1e3 * rtt:g} ms round trip), " if rtt else ""
        say(f"started the robot side, {relay}the operator side: their clocks start in "
            f"{lead:g} s and run {duration:g} s; the comparison and the report follow (logs "
            f"in {out})")
        for which, (prefix, net) in _side_links(rtt is not None, endpoint, side_connect).items():
            if foxglove is not None:  # the operator side on the port given, the robot side next
                net = [*net, "--foxglove", str(foxglove + (1 if which == "robot" else 0))]
            logs[which] = (out / f"{which}.log").open("wb")
            args = [which, scenario, "--prefix", prefix, *net, *common, "--start-at",
                    repr(start_at), "--key-file", str(key),
                    *(["--no-report"] if which == "robot" else []), *tls[which], *cpu[which]]
            procs.append(subprocess.Popen(wrap[which] + exe + args, stdout=logs[which],
                                          stderr=subprocess.STDOUT))
        sides = dict(zip(("robot", "operator"), procs[-2:], strict=True))
        stalled = wait_by_progress(sides, {n: out / f"{n}.rows" for n in sides}, lead)
        if stalled:
            raise MmteleError("; ".join(stalled) + f" (logs in {str(out)!r})")
        if rtt is not None:
            procs[0].send_signal(signal.SIGTERM)
            procs[0].wait(timeout=30.0)
    finally:
        for p in procs:
            if p.poll() is None:
                p.kill()
        for f in logs.values():
            f.close()
    names = (["relay"] if rtt is not None else []) + ["robot", "operator"]
    say("the sides are done: comparing with an in-process run and writing the report")
    _refuse_a_failed_process(names, procs, folder, out)
    summary = summarise(out, scenario, overrides, rtt, report)
    if hosts is not None:  # the kernel's counters: the traffic crossed the pairs
        summary["veth_bytes"] = {role: hosts.link_bytes(role) for role in ("operator", "robot")}
    folder.finish("complete")
    return summary


STALL = 90.0
"""How long a live side may run without its journal growing before a run ends it [s]: more
than any pause a loaded machine gave a side in this project's runs (about 10 s), far less than
a user would wait on a side that hangs."""


def wait_by_progress(procs: dict[str, subprocess.Popen[bytes]], journals: dict[str, Path],
                     lead: float, stall: float = STALL, poll: float = 0.5) -> list[str]:
    """Wait for each process to end for as long as its journal grows: a side slower than real
    time (the Franka stand-in's simulator runs at 0.25-0.4x) is waited on, however long it
    takes. One whose journal has not grown for ``stall`` seconds (plus ``lead``, its start,
    before its first row) is stopped with SIGTERM, which has it write what it holds; returns
    one sentence for each stopped."""
    t0 = time.monotonic()
    size = dict.fromkeys(procs, -1)
    changed = dict.fromkeys(procs, t0)
    stopped: list[str] = []
    ended: dict[str, float] = {}  # stopped, and when
    while any(p.poll() is None for p in procs.values()):
        now = time.monotonic()
        for name, p in procs.items():
            if p.poll() is not None:
                continue
            if name in ended:
                if now - ended[name] > 30.0:  # it did not stop as asked either
                    p.kill()
                continue
            try:
                n = journals[name].stat().st_size
            except OSError:
                n = 0
            if n != size[name]:
                size[name], changed[name] = n, now
            elif now - changed[name] > stall + (lead if n == 0 else 0.0):
                p.send_signal(signal.SIGTERM)
                ended[name] = now
                what = "the robot side" if name == "robot" else "the operator side"
                stopped.append(f"{what} made no progress for {now - changed[name]:.0f} s (its "
                               f"journal {'never started' if n == 0 else 'stopped growing'}) "
                               "and was stopped")
        time.sleep(poll)
    for p in procs.values():
        p.wait()
    return stopped


def _in_process_last(sc: Any, n: int) -> np.ndarray | None:
    """The last record row of ``sc`` run in one process for ``n`` ticks, on the robot's own
    engine (NaN if it made none); for a robot that is not simulated, its registry's reference
    (a recording's offline replay), or None (hardware: nothing to compare with)."""
    from mmtele.record import COLUMNS
    from mmtele.simulation import build

    last: list[np.ndarray] = []
    kind = robot_kind(sc)
    if kind.reference is not None:
        return np.asarray(load(kind.reference)(sc, n))
    if not kind.simulated:
        return None
    if kind.simulation is not None:
        load(kind.simulation)(sc).general.run_streaming(sink=lambda blk: last.append(blk[-1]))
    else:
        sim = build(sc, keep=False)
        while sim.k < n:
            k0 = sim.k
            if sim.advance(n - sim.k) == 0:
                break
            if sim.k >= n:
                last.append(sim.rows(k0, sim.k)[-1])
    return last[-1] if last else np.full(len(COLUMNS), np.nan)


def _bag_of(out: Path, merged: Any, sc: Any) -> dict[str, Any] | None:
    """The merged record as a ROS 2 bag in ``out/bag`` (None without the bag extra)."""
    import importlib.util

    if importlib.util.find_spec("rosbags") is None:
        return None
    from mmtele.bag.writer import BagRecorder

    bag = BagRecorder(out / "bag", sc.dt, custom_data={"mmtele_live": "teleop"})
    # tick k's messages are stamped k h: on /omega_x/pose that is command number k
    row = 0
    for blk in merged.blocks(merged.columns):
        bag.write_rows(row, blk, merged.columns)
        row += blk.shape[0]
    return {"path": str(out / "bag"), "messages_per_topic": bag.topic_counts}


def summarise(out: Path, scenario: str, overrides: list[str], rtt: float | None,
              report: bool) -> dict[str, Any]:
    """The teleop run folder's summary: both sides' timing and packets, and the live estimates
    against an in-process simulation of the same scenario and link."""
    from mmtele.analysis.live import compare_estimates, link_sequences, merge_sides
    from mmtele.analysis.summary import compute_metrics
    from mmtele.analysis.timeseries import write_metrics
    from mmtele.record import COLUMNS
    from mmtele.scenario import load_scenario

    cols = tuple(COLUMNS)
    sides, robot_src, op_src, merged, n = merge_sides(out)
    one_way = f"{(rtt or 0.0) / 2.0} s"
    sc = load_scenario(scenario, [*overrides, f"channel.forward.delay={one_way}",
                                  f"channel.backward.delay={one_way}"])
    # the same scenario in one process, as far as the live run went (which --duration may have
    # made longer than the scenario's own)
    sc = sc.model_copy(update={"duration": n * sc.dt})
    last = _in_process_last(sc, n)
    estimates = {} if last is None else compare_estimates(merged.last(cols), last)
    start_skew = sides["operator"]["started_unix_s"] - sides["robot"]["started_unix_s"]
    summary = {"duration_s": n * 1e-3, "rtt_s": rtt, "sides": sides,
               "start_skew_s": start_skew, "estimates": estimates,
               "link": link_sequences(op_src, robot_src, n, start_skew)}
    bag = _bag_of(out, merged, sc)
    if bag is not None:
        summary["bag"] = {**bag, "commands_sent": sides["operator"]["commands_sent"],
                          "param_packets_sent": sides["robot"]["params_sent"]}
    if (out / "relay.json").is_file():
        summary["relay"] = json.loads((out / "relay.json").read_text(encoding="utf-8"))
    metrics = compute_metrics(merged, cols, sc, {
        "samples_rejected": sides["robot"].get("samples_rejected")})
    metrics["live"] = summary
    from mmtele.analysis.claims import conclude
    from mmtele.analysis.timeseries import write_scenario

    # so that mmtele report can redraw this folder: a valid scenario as long as the live run,
    # its protocol cut where the run ended (the comparison above ran the uncut one, whose ticks
    # up to there are the same script)
    saved = sc
    if n * sc.dt < load_scenario(scenario, overrides).duration:
        saved = cut_scenario(scenario, [*overrides, f"channel.forward.delay={one_way}",
                                        f"channel.backward.delay={one_way}"], n * sc.dt)
    write_scenario(out / "scenario.yaml", saved)
    conclude(sc, metrics)
    write_metrics(out / "metrics.json", metrics)
    if report:
        from mmtele.runs import write_report

        write_report(out, merged, cols, sc, metrics)
    return summary
