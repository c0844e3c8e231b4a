"""The ``mmtele`` command line.

::

    mmtele run [SCENARIO] [--out DIR] [--set key.sub=value ...]   run into runs/<name>/
    mmtele report RUN_DIR                                         regenerate a run's report
    mmtele scenarios                                              list the scenarios
    mmtele study estimators [--seeds N] [--scheduler ADDRESS]     the estimator study, on Dask
    mmtele study delay [--scheduler ADDRESS]                      architectures against delay
    mmtele replay BAG_OR_RUN [--scenario S] [--topic OURS=THEIRS]  estimators over a recording

Errors a user can cause (a bad scenario, a missing run folder) print one line and exit with
status 2; nothing prints a traceback.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import Any

from mmtele import __version__
from mmtele.backends.registry import DEVICES, ROBOTS
from mmtele.errors import MmteleError


def _summary_table(metrics: dict[str, Any]) -> str:
    from mmtele.analysis.console import summary_table

    return summary_table(metrics)


def _cmd_run(args: argparse.Namespace) -> int:
    from mmtele.extras import require_backend
    from mmtele.runs import check_viewable, execute
    from mmtele.scenario import load_scenario

    sc = load_scenario(args.scenario, args.set)
    require_backend(sc)  # a need the scenario states: named before anything
    if args.view:
        check_viewable(sc)
    out = Path(args.out) if args.out else Path("runs") / sc.name
    bar = None
    progress = None
    if not args.no_progress and sc.duration >= 10.0:
        from tqdm import tqdm

        bar = tqdm(total=sc.n_ticks, unit="tick", unit_scale=True, desc=f"run {sc.name}",
                   file=sys.stderr, leave=False)
        progress = bar.update
    try:
        metrics, run_dir = execute(sc, out, progress=progress, report=not args.no_report,
                                   bag=args.bag, record=args.record, force=args.force,
                                   view=args.view)
    finally:
        if bar is not None:
            bar.close()
    print(f"scenario {sc.name} ({sc.duration:g} s, seed {sc.seed})")
    print(_summary_table(metrics))
    shown = not args.no_report and args.record != "none"
    print(f"report: {run_dir / 'report.html'}" if shown else f"run: {run_dir}")
    if args.bag:
        print(f"bag: {run_dir / 'bag'}")
    return 0


def _cmd_replay(args: argparse.Namespace) -> int:
    from mmtele.bag.reader import parse_topic_map
    from mmtele.bag.table import parse_column_map
    from mmtele.runs import default_replay_folder, replay_into

    src = Path(args.source)
    out = Path(args.out) if args.out else default_replay_folder(src)
    metrics, run_dir = replay_into(src, out, scenario=args.scenario, overrides=args.set,
                                   topic_map=parse_topic_map(args.topic),
                                   finger_axis=args.finger_axis, report=not args.no_report,
                                   force=args.force, column_map=parse_column_map(args.column),
                                   wrist_force=args.wrist_force, finger_side=args.finger_side)
    r = metrics["replay"]
    bad = r["rejected_samples"]
    print(f"replayed {r['ticks']} ticks of {r['kind']} {r['source']}: samples refused and held "
          f"over: {bad['nan']} missing, {bad['infinite']} infinite, {bad['out_of_range']} out "
          "of range" + (f"; skipped damaged files {', '.join(r['skipped_files'])}"
                        if r["skipped_files"] else ""))
    for note in r.get("notes", []):
        print(f"  {note}")
    print(_summary_table(metrics))
    print(f"report: {run_dir / 'report.html'}" if not args.no_report else f"run: {run_dir}")
    return 0


def _cmd_report(args: argparse.Namespace) -> int:
    from mmtele.runs import regenerate

    metrics, path = regenerate(Path(args.run_dir))
    inc = metrics.get("incomplete")
    if inc:
        print(f"mmtele report: the run in {args.run_dir} is incomplete ({inc['ticks']} of "
              f"{inc['of']} ticks, manifest {inc.get('manifest')}); its report says so",
              file=sys.stderr)
    print(_summary_table(metrics))
    print(f"report: {path}")
    return 1 if inc and not args.incomplete_ok else 0


def _cmd_scenarios(args: argparse.Namespace) -> int:
    from mmtele.scenario import list_scenarios, load_scenario

    found = list_scenarios()
    if not found:
        print("no scenarios found (looked in $MMTELE_SCENARIOS, ./scenarios and the package's own)")
        return 0
    width = max(len(n) for n in found)
    for name, path in found.items():
        try:
            sc = load_scenario(path)
            desc = " ".join(sc.description.split()) or "-"
            line = f"{name:{width}s}  {sc.duration:6.0f} s  {desc}"
        except MmteleError as exc:
            line = f"{name:{width}s}  INVALID: {exc}"
        print(line if len(line) <= 160 else line[:157] + "...")
    return 0


def _cmd_sweep(args: argparse.Namespace) -> int:
    from mmtele.sweeps.runner import run_sweep
    from mmtele.sweeps.spec import SweepError, expand, find_spec, load_spec

    spec = load_spec(find_spec(args.spec))
    if args.workers is not None and not 1 <= args.workers <= 1024:
        raise SweepError(f"--workers {args.workers}: give 1 to 1024")
    if args.max_runs is not None:
        if args.max_runs < 1:
            raise SweepError(f"--max-runs {args.max_runs}: give a number of runs, at least 1")
        spec = spec.model_copy(update={"max_runs": args.max_runs})
    n = len(expand(spec, f"sweep {spec.name}"))  # every run validated before any starts
    out = Path(args.out) if args.out else Path("runs") / f"sweep-{spec.name}"
    print(f"mmtele: sweep {spec.name}: {n} runs into {out}", file=sys.stderr, flush=True)
    c = run_sweep(spec, out, args.keep, args.scheduler, args.workers,
                  progress=not args.no_progress)
    print(f"{c['runs']} runs: {c['completed']} completed, {c['failed']} failed, "
          f"{c['skipped']} done before")
    print(f"table: {out / 'results.parquet'}\nreport: {out / 'report.html'}")
    return 1 if c["failed"] else 0


def _cmd_study(args: argparse.Namespace) -> int:
    out = Path(args.out) if args.out else Path("runs") / f"study-{args.study}"

    def say(msg: str) -> None:
        if not args.quiet:
            print(f"  {msg}", file=sys.stderr)

    from mmtele.sweeps.spec import SweepError

    if args.workers is not None and not 1 <= args.workers <= 1024:
        raise SweepError(f"--workers {args.workers}: give 1 to 1024")
    from mmtele.studies import Where

    where = Where(args.scheduler, args.workers, bar=not args.quiet)
    if args.study == "delay":
        from mmtele.studies import delay

        results = delay.run_study(out, progress=say, quick=args.quick, where=where)
        summary_lines = delay.summary_lines
    else:
        from mmtele.studies import estimators

        results = estimators.run_study(out, seeds=args.seeds, progress=say, quick=args.quick,
                                       mujoco=args.mujoco, where=where)
        summary_lines = estimators.summary_lines
    print("\n".join(summary_lines(results)))
    print(f"report: {out / 'report.html'}")
    return 0


def _net(args: argparse.Namespace) -> Any:
    from mmtele.runtime.commands import Net
    from mmtele.runtime.transport import TlsFiles

    tls = None
    if args.tls_ca is not None:
        tls = TlsFiles(Path(args.tls_ca), Path(args.tls_cert) if args.tls_cert else None,
                       Path(args.tls_key) if args.tls_key else None, args.mtls)
    elif args.tls_cert or args.tls_key or args.mtls:
        raise MmteleError("TLS needs --tls-ca, the certificate authority the peers trust")
    return Net(args.prefix, tuple(args.listen), tuple(args.connect),
               Path(args.key_file) if args.key_file else None, tls,
               bool(getattr(args, "take_over", False)), args.zenoh_transport == "lowlatency",
               no_key=args.no_key)


def _cmd_side(args: argparse.Namespace) -> int:
    from mmtele.runtime.commands import run_side_process

    return run_side_process(args.side, args.scenario, _with_backend(args), args.duration,
                            _net(args), Path(args.out), args.start_at, args.foxglove, args.cpu,
                            args.io_cpu, report=not getattr(args, "no_report", False))


def _with_backend(args: argparse.Namespace) -> list[str]:
    """The command's ``--set`` overrides, with ``--backend`` as ``robot.backend`` and
    ``--device`` as ``operator_side.device.backend``."""
    out = list(args.set)
    if getattr(args, "backend", None):
        out.append(f"robot.backend={args.backend}")
    if getattr(args, "device", None):
        out.append(f"operator_side.device.backend={args.device}")
    if getattr(args, "robot_ip", None):
        out.append(f"robot.franka.ip={args.robot_ip}")
    if getattr(args, "ros2", False):
        out.append("ros2.publish=true")
    return out


def _backend_arg(p: argparse.ArgumentParser) -> None:
    p.add_argument("--backend", choices=list(ROBOTS), default=None,
                   help="the robot: " + "; ".join(
                       f"{k.name}, {k.says}" + (f" (the {k.extra} extra)" if k.extra else "")
                       for k in ROBOTS.values()) + "; default: the scenario's robot.backend")
    p.add_argument("--robot-ip", default=None,
                   help="the Franka robot's address (robot.franka.ip)")
    p.add_argument("--ros2", action="store_true",
                   help="publish the side's record on ROS 2 topics (ros2.publish; the ros2 "
                   "extra)")


def _device_arg(p: argparse.ArgumentParser) -> None:
    p.add_argument("--device", choices=list(DEVICES), default=None,
                   help="the operator's device: " + "; ".join(
                       f"{k.name}, {k.says}" + (f" (the {k.extra} extra)" if k.extra else "")
                       for k in DEVICES.values()) + "; default: the scenario's "
                   "operator_side.device.backend")


def _cmd_relay(args: argparse.Namespace) -> int:
    from mmtele.runtime.commands import run_relay_process

    return run_relay_process(_net(args), args.duration, args.link,
                             Path(args.out) if args.out else None, args.cpu)


def _cmd_keygen(args: argparse.Namespace) -> int:
    from mmtele.runtime.auth import keygen

    path = keygen(Path(args.file), force=args.force)
    print(f"wrote a new link key to {path} (readable by you only); give it to each side and "
          "the relay with --key-file")
    return 0


def _security_args(p: argparse.ArgumentParser, operator: bool = False) -> None:
    p.add_argument("--key-file", default=None, metavar="FILE",
                   help="the link's key (mmtele keygen FILE), for peers on other machines; "
                   "without it, your own key in ~/.config/mmtele/link.key, loopback only")
    p.add_argument("--no-key", action="store_true",
                   help="no key: integrity tags only, loopback only, no --take-over")
    p.add_argument("--tls-ca", default=None, metavar="PEM",
                   help="Zenoh TLS for tls/ endpoints: the certificate authority to trust")
    p.add_argument("--tls-cert", default=None, metavar="PEM", help="this process's certificate")
    p.add_argument("--tls-key", default=None, metavar="PEM", help="its private key")
    p.add_argument("--mtls", action="store_true",
                   help="mutual TLS: a listener asks every peer for a certificate")
    p.add_argument("--zenoh-transport", choices=["lowlatency", "default"], default="lowlatency",
                   help="Zenoh's unicast transport: lowlatency (no batching or priorities; "
                   "the default) or Zenoh's default one; every peer must use the same")
    if operator:
        p.add_argument("--take-over", action="store_true",
                       help="take the robot side from another operator that is still there "
                       "(logged and counted on both sides)")


def _cmd_teleop(args: argparse.Namespace) -> int:
    from mmtele.runtime.commands import teleop
    from mmtele.units import parse_quantity

    try:
        rtt = None if args.rtt in ("none", "0") else parse_quantity(args.rtt, "time")
    except ValueError as exc:
        raise MmteleError(f"--rtt {args.rtt!r}: {exc}") from None
    if rtt is not None and not (math.isfinite(rtt) and 0.0 < rtt <= 10.0):
        raise MmteleError(f"--rtt {args.rtt!r}: give a round trip above 0 and at most 10 s, "
                          "or none")
    out = Path(args.out) if args.out else _fresh_folder(Path("runs"), "teleop")
    if args.netns:
        from mmtele.runtime.netns import Hosts

        if args.foxglove is not None:
            raise MmteleError("--foxglove serves on this machine's loopback, which a side in "
                              "its own namespace cannot reach: leave one of them out")
        with Hosts() as hosts:
            s = teleop(args.scenario, _with_backend(args), args.duration, rtt, out.resolve(),
                       report=not args.no_report, pin=not args.no_pin, force=args.force,
                       hosts=hosts)
        print(f"two hosts: the operator side at {hosts.address['operator']}, the relay at "
              f"{hosts.address['relay_operator']} and {hosts.address['relay_robot']}, the robot "
              f"side at {hosts.address['robot']}, with mutual TLS; the operator's link carried "
              f"{s['veth_bytes']['operator']['tx_bytes']} bytes out and "
              f"{s['veth_bytes']['operator']['rx_bytes']} in")
    else:
        s = teleop(args.scenario, _with_backend(args), args.duration, rtt, out,
                   report=not args.no_report, foxglove=args.foxglove, pin=not args.no_pin,
                   force=args.force)
    for side in ("robot", "operator"):
        d = s["sides"][side]
        c = d["clock"]
        print(f"{side:7s} {c['ticks']} ticks: CPU per tick p50 {c['cpu_cost']['p50_us']:.0f} "
              f"p99 {c['cpu_cost']['p99_us']:.0f} max {c['cpu_cost']['max_us']:.0f} us "
              f"(loop thread {c.get('loop_thread_cpu_per_tick_us', float('nan')):.0f}, process "
              f"{d.get('process_cpu_per_tick_us', float('nan')):.0f} us per tick); "
              f"late p50 {c['lateness']['p50_us']:.0f} p99 {c['lateness']['p99_us']:.0f} "
              f"max {c['lateness']['max_us']:.0f} us; {c['missed_deadlines']} missed")
        if d.get("host_pauses_before_start"):
            hp = d["host_pauses_before_start"]
            print(f"{'':7s} before the start, {hp['lost_pct']:.1f} % of its time went in "
                  f"{hp['per_second']:.0f} pauses/s over 50 us that its CPU clock ran through "
                  f"(longest {hp['longest_us']:.0f} us)")
    for kind, v in s["link"].items():
        if v["sent_to_use_p50_ms"] is not None:
            print(f"{kind:10s} {v['sent']} sent, {v['used']} used; sent to first use "
                  f"p50 {v['sent_to_use_p50_ms']:.1f} p99 {v['sent_to_use_p99_ms']:.1f} ms")
    for p, v in s["estimates"].items():
        sd = v.get("difference_in_std")
        print(f"{p:4s} live {v['live']:.6g}  in-process {v['in_process']:.6g}  "
              f"({v['difference_pct']:+.2f} %" + (f", {sd:+.2f} std)" if sd is not None else ")"))
    from mmtele.analysis.live import verdict

    print(verdict(s))
    print(f"report: {out / 'report.html'}" if not args.no_report else f"run: {out}")
    return 0




def _fresh_folder(parent: Path, stem: str) -> Path:
    """A new folder name for one run: ``parent/stem-YYYYmmdd-HHMMSS`` (``-2``, ``-3``... if two
    start in the same second); claimed by the run, so two runs never share it."""
    import time

    base = f"{stem}-{time.strftime('%Y%m%d-%H%M%S')}"
    path, i = parent / base, 2
    while path.exists():
        path, i = parent / f"{base}-{i}", i + 1
    return path


def _instant(text: str) -> float:
    """A time in a run on the command line [s]: finite, not negative."""
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number of seconds") from None
    if not (math.isfinite(v) and v >= 0.0):
        raise argparse.ArgumentTypeError(f"{text} s: give a time of 0 s or later")
    return v


def _seconds(text: str) -> float:
    """A duration on the command line: finite, positive, at most a day."""
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number of seconds") from None
    if not (math.isfinite(v) and 0.0 < v <= 86400.0):
        raise argparse.ArgumentTypeError(f"{text} s: give a duration above 0 and at most "
                                         "86400 s (a day)")
    return v


def _side_args(p: argparse.ArgumentParser, default_out: str) -> None:
    p.add_argument("scenario", nargs="?", default="live", help="scenario (default: live)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override a scenario key (repeatable)")
    p.add_argument("--duration", type=_seconds, default=20.0,
                   help="seconds to run (default 20)")
    p.add_argument("--prefix", default="mmtele", help="Zenoh key prefix (default mmtele)")
    p.add_argument("--listen", action="append", default=[], metavar="ENDPOINT",
                   help="Zenoh endpoint to listen on, e.g. tls/0.0.0.0:7447 with --key-file "
                   "(repeatable; beyond loopback only with a key); with "
                   "neither --listen nor --connect the robot side listens on "
                   "tcp/127.0.0.1:7447 and the operator side connects to it")
    p.add_argument("--connect", action="append", default=[], metavar="ENDPOINT",
                   help="Zenoh endpoint to connect to, e.g. tcp/192.168.1.20:7447")
    p.add_argument("--out", default=default_out, help=f"folder to write (default {default_out})")
    p.add_argument("--start-at", type=float, default=None, metavar="UNIX_TIME",
                   help="start the clock at this wall-clock time (to start two sides together)")
    p.add_argument("--foxglove", type=int, default=None, metavar="PORT",
                   help="stream to Foxglove on ws://127.0.0.1:PORT (the view extra)")
    _cpu_arg(p)
    p.add_argument("--io-cpu", type=int, action="append", default=None, metavar="N",
                   help="run the side's other threads (Zenoh's, the sender) on CPU N, and only "
                   "the loop on --cpu (repeatable)")


def _cpu_arg(p: argparse.ArgumentParser) -> None:
    p.add_argument("--cpu", type=int, action="append", default=None, metavar="N",
                   help="run on CPU N only (repeatable; default: any): the whole process, or "
                   "a side's loop alone with --io-cpu")


def _add_run(sub: Any) -> None:
    """"mmtele run": a scenario into a run folder and its report."""
    run = sub.add_parser("run", help="run a scenario and write its report")
    run.add_argument("scenario", nargs="?", default="paper",
                     help="scenario name or YAML path (default: paper)")
    run.add_argument("--out", help="run folder (default: runs/<scenario name>)")
    run.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                     help="override a scenario key, e.g. --set seed=2 (repeatable; a shorter "
                     "duration cuts the protocol, with a warning that says what it cut)")
    run.add_argument("--no-progress", action="store_true", help="no progress bar")
    run.add_argument("--no-report", action="store_true", help="skip figures and HTML")
    run.add_argument("--record", choices=["full", "summary", "none"], default="full",
                     help="what the run folder keeps: full (the time series too, default), "
                     "summary (metrics and report), none (metrics only)")
    run.add_argument("--force", action="store_true",
                     help="replace the previous run in --out (only the files its manifest "
                     "lists are removed)")
    run.add_argument("--bag", action="store_true",
                     help="also record the run as a ROS 2 bag (MCAP) in RUN_DIR/bag")
    run.add_argument("--view", action="store_true",
                     help="show the MuJoCo robot (robot.backend: mujoco) in MuJoCo's "
                     "interactive viewer as it runs, paced to real time (needs a display)")
    run.set_defaults(func=_cmd_run)


def _add_replay(sub: Any) -> None:
    """"mmtele replay": the estimators offline over a recording."""
    rp = sub.add_parser("replay", help="run the estimators offline over a recording")
    rp.add_argument("source", help="a ROS 2 bag folder, a run folder, a Parquet time series or a "
                    "live side's journal (.rows)")
    rp.add_argument("--scenario", help="scenario for the robot side (default: the one the "
                    "recording carries, else paper)")
    rp.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="override a scenario key, e.g. --set estimation.flexible.method="
                    "gauss_newton (repeatable)")
    rp.add_argument("--topic", action="append", default=[], metavar="OURS=THEIRS",
                    help="read our topic OURS from the bag's THEIRS (repeatable)")
    rp.add_argument("--finger-axis", choices=["x", "y", "z"], default="y",
                    help="the finger force's axis in its WrenchStamped (default y)")
    rp.add_argument("--column", action="append", default=[], metavar="OURS=THEIRS",
                    help="read our column OURS (t, F1_meas, w_meas, p_ee_x_meas, ...) from a "
                    "Parquet table's THEIRS (repeatable)")
    rp.add_argument("--wrist-force", choices=["object", "hand"], default="object",
                    help="what the wrist force is: the force on the object, m (a - g), as "
                    "mmtele records it (default), or the load on the hand (negated)")
    rp.add_argument("--finger-side", choices=["plus-y", "minus-y"], default="plus-y",
                    help="the side of the closing axis y on which the finger-force sensor sits "
                    "(default plus-y; minus-y mirrors the recording's y axis)")
    rp.add_argument("--out", help="run folder (default: runs/replay-<source name>, with the "
                    "folder it lies in for a run's own bag or time series: "
                    "runs/replay-<run>-bag)")
    rp.add_argument("--no-report", action="store_true", help="skip figures and HTML")
    rp.add_argument("--force", action="store_true",
                    help="replace the previous run in --out (only its own files)")
    rp.set_defaults(func=_cmd_replay)


def _add_report(sub: Any) -> None:
    """"mmtele report": a run folder's figures and report again."""
    rep = sub.add_parser("report", help="regenerate the figures and report of a run folder")
    rep.add_argument("run_dir", help="a run folder, as mmtele run, replay or teleop wrote it")
    rep.add_argument("--incomplete-ok", action="store_true",
                     help="exit 0 for an incomplete run too (its report still says so)")
    rep.set_defaults(func=_cmd_report)


def _add_export(sub: Any) -> None:
    """"mmtele export": a run's time series as CSV or MATLAB."""
    ex = sub.add_parser("export", help="a run's time series as CSV or a MATLAB .mat file")
    ex.add_argument("source", help="a run folder, or a Parquet time series")
    ex.add_argument("--format", choices=["csv", "mat", "parquet"], default="csv",
                    help="csv (a line of names, one of units, a line per tick, NaN empty; "
                    "default), mat (a variable per column and a struct of units, MATLAB's "
                    "load) or parquet (the columns and ticks asked for)")
    ex.add_argument("--out", help="the file to write (default: beside the time series, "
                    "timeseries.csv, timeseries.mat or timeseries-export.parquet)")
    ex.add_argument("--columns", default=None, metavar="A,B,...",
                    help="these columns only, with t (docs/columns.md lists them)")
    ex.add_argument("--start", type=_instant, default=None,
                    help="keep the ticks from this time [s] (default: the run's first)")
    ex.add_argument("--end", type=_instant, default=None,
                    help="keep the ticks before this time [s] (default: to the end)")
    ex.add_argument("--no-units", action="store_true",
                    help="csv: no line of units under the names")
    ex.add_argument("--force", action="store_true", help="replace the file --out names")
    ex.set_defaults(func=_cmd_export)


def _cmd_export(args: argparse.Namespace) -> int:
    from mmtele.analysis.export import export

    cols = [c.strip() for c in args.columns.split(",") if c.strip()] if args.columns else None
    out = export(Path(args.source), args.format, Path(args.out) if args.out else None, cols,
                 not args.no_units, args.force, args.start, args.end)
    print(f"wrote {out}")
    return 0


def _add_study(sub: Any) -> None:
    """"mmtele study": a shipped study and its report."""
    st = sub.add_parser("study", help="run a study and write its report")
    st.add_argument("study", choices=["estimators", "delay"],
                    help="estimators (every estimator on every case) or delay (each "
                    "architecture at each delay)")
    st.add_argument("--out", help="study folder (default: runs/study-<name>)")
    st.add_argument("--seeds", type=int, default=16, help="seeds for the efficiency runs")
    st.add_argument("--quiet", action="store_true", help="no progress lines")
    st.add_argument("--quick", action="store_true",
                    help="a smoke run: two estimator cases and two estimators, or three delays")
    st.add_argument("--mujoco", action="store_true",
                    help="estimators: also the MuJoCo cases, a Panda holding a flexcomp block "
                    "(the mujoco extra; about 8 minutes, with --quick one case)")
    st.add_argument("--scheduler", metavar="ADDRESS", default=None,
                    help="a running Dask scheduler (tcp://host:8786); default: a local cluster")
    st.add_argument("--workers", type=int, default=None,
                    help="the local cluster's worker processes (default: one per core)")
    st.set_defaults(func=_cmd_study)


def _add_sweep(sub: Any) -> None:
    """"mmtele sweep": a sweep spec on Dask."""
    sw = sub.add_parser("sweep", help="run a sweep spec on Dask (the sweep extra)")
    sw.add_argument("spec", help="a sweep spec (YAML; docs/sweeps.md), or the name of a shipped "
                    "one (delay-methods)")
    sw.add_argument("--out", help="the sweep's folder (default: runs/sweep-<name>)")
    sw.add_argument("--scheduler", metavar="ADDRESS", default=None,
                    help="a running Dask scheduler (tcp://host:8786); default: a local cluster")
    sw.add_argument("--workers", type=int, default=None,
                    help="local workers (default: one per core)")
    sw.add_argument("--keep", choices=["none", "metrics", "full"], default="none",
                    help="what each run leaves besides its row: nothing, its metrics, its "
                    "whole folder (default none)")
    sw.add_argument("--no-progress", action="store_true", help="no progress bar")
    sw.add_argument("--max-runs", type=int, default=None, metavar="N", help="allow up to N "
                    "runs (default: the spec's max_runs, 10000 unless it says more)")
    sw.set_defaults(func=_cmd_sweep)


def _add_sides(sub: Any) -> None:
    """"mmtele robot" and "mmtele operator": one live side each."""
    for which, alias, helptext in (
            ("robot", "slave", "run the robot side live (Zenoh; alias: slave)"),
            ("operator", "master", "run the operator side live (Zenoh; alias: master)")):
        sp = sub.add_parser(which, aliases=[alias], help=helptext)
        _side_args(sp, "runs/live")
        if which == "robot":
            _backend_arg(sp)
            sp.add_argument("--no-report", action="store_true",
                            help="no report of the robot side's own record (OUT/robot-report/)")
        else:
            _device_arg(sp)
        _security_args(sp, operator=which == "operator")
        sp.set_defaults(func=_cmd_side, side=which)


def _add_relay(sub: Any) -> None:
    """"mmtele relay": the delay and loss emulator between the sides."""
    rl = sub.add_parser("relay", help="delay and loss emulator between the two sides")
    rl.add_argument("--prefix", default="mmtele",
                    help="the key expressions' prefix, as the sides' --prefix (default mmtele)")
    rl.add_argument("--listen", action="append", default=[], metavar="ENDPOINT",
                    help="a Zenoh endpoint to listen on, e.g. tcp/127.0.0.1:7447 (repeatable)")
    rl.add_argument("--connect", action="append", default=[], metavar="ENDPOINT",
                    help="a Zenoh endpoint to connect to (repeatable)")
    rl.add_argument("--duration", type=_seconds, default=3600.0,
                    help="how long to run [s] (default 3600)")
    rl.add_argument("--link", default="{delay: 50 ms}",
                    help="each direction's link, as a scenario's channel.forward (YAML)")
    rl.add_argument("--out", help="folder for relay.json")
    _cpu_arg(rl)
    _security_args(rl)
    rl.set_defaults(func=_cmd_relay)


def _add_keygen(sub: Any) -> None:
    """"mmtele keygen": a new key for the live link."""
    kg = sub.add_parser("keygen", help="write a new key for the live link")
    kg.add_argument("file", help="where to write it (mode 600)")
    kg.add_argument("--force", action="store_true", help="replace a key already there")
    kg.set_defaults(func=_cmd_keygen)


def _add_teleop(sub: Any) -> None:
    """"mmtele teleop": both sides and the relay on this machine."""
    tp = sub.add_parser("teleop", help="robot side, relay and operator side on this machine")
    tp.add_argument("scenario", nargs="?", default="live",
                    help="scenario name or YAML path (default: live)")
    tp.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="override a scenario key in both sides (repeatable)")
    tp.add_argument("--duration", type=_seconds, default=20.0,
                    help="how long the sides run [s] (default 20)")
    _backend_arg(tp)
    _device_arg(tp)
    tp.add_argument("--rtt", default="100 ms", help="round trip through the relay; none: no relay")
    tp.add_argument("--out", help="run folder (default: a new runs/teleop-<date>-<time>)")
    tp.add_argument("--force", action="store_true",
                    help="replace the previous teleop run in --out (only its own files)")
    tp.add_argument("--no-report", action="store_true", help="skip figures and HTML")
    tp.add_argument("--foxglove", type=int, default=None, metavar="PORT",
                    help="live view: the operator side on ws://127.0.0.1:PORT, the robot side "
                    "on PORT+1")
    tp.add_argument("--netns", action="store_true",
                    help="each process in a network namespace of its own, joined by veth "
                    "pairs, with mutual TLS: two hosts on one machine (root; docs/runtime.md)")
    tp.add_argument("--no-pin", action="store_true",
                    help="let the processes run on any CPU (default, with two or more: the "
                    "robot side's loop alone on one, every other thread on another)")
    tp.set_defaults(func=_cmd_teleop)


def _add_scenarios(sub: Any) -> None:
    """"mmtele scenarios": the scenarios there are."""
    sc = sub.add_parser("scenarios", help="list the scenarios")
    sc.set_defaults(func=_cmd_scenarios)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="mmtele", description="Model-mediated teleoperation of a flexible object.")
    parser.add_argument("--version", action="version", version=f"mmtele {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)
    _add_run(sub)
    _add_replay(sub)
    _add_report(sub)
    _add_export(sub)
    _add_study(sub)
    _add_sweep(sub)
    _add_sides(sub)
    _add_relay(sub)
    _add_keygen(sub)
    _add_teleop(sub)
    _add_scenarios(sub)
    return parser


def _one_line_warning(message: Warning | str, category: type[Warning], filename: str,
                      lineno: int, file: Any = None, line: str | None = None) -> None:
    print(f"mmtele: warning: {' '.join(str(message).split())}", file=sys.stderr)


def main(argv: list[str] | None = None) -> int:
    import warnings

    from mmtele.heap import fix_mmap_threshold

    fix_mmap_threshold()  # an analysis's windows, mapped and unmapped, not holes in the heap
    parser = build_parser()
    args = parser.parse_args(argv)
    shown, warnings.showwarning = warnings.showwarning, _one_line_warning  # one line too
    try:
        from mmtele.extras import check

        check(args)  # a missing extra is named before anything starts
        return int(args.func(args))
    except MmteleError as exc:
        print(f"mmtele: error: {' '.join(str(exc).split())}", file=sys.stderr)  # one line
        return 2
    except KeyboardInterrupt:
        print("mmtele: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # the reader of our output went away (| head): nothing to say
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 1
    finally:
        warnings.showwarning = shown


if __name__ == "__main__":
    sys.exit(main())
