"""Run the thesis experiment in-process and print its headline figures.

    python examples/quickstart.py            # the full 150 s paper scenario
    python examples/quickstart.py --short    # 20 s, both bands compressed (what the tests run)
    python examples/quickstart.py --plot     # also draw the figures into ./runs/quickstart/
"""

from __future__ import annotations

import argparse
from pathlib import Path

from mmtele.analysis.claims import conclude
from mmtele.analysis.console import summary_table
from mmtele.analysis.summary import compute_metrics
from mmtele.scenario import load_scenario
from mmtele.simulation import build

SHORT = [
    "duration=20",
    "operator.motion=[{start: 2, duration: 8, frequency: 0.5, amplitude: [0.075, 0.075],"
    " phase: [0, 1.5708]}, {start: 11, duration: 8, frequency: 0.12, amplitude: [0.075, 0.075],"
    " phase: [0, 1.5708]}]",
    "analysis.inertial_windows={fast: [4, 10], slow: [12, 19]}",
    "analysis.flexible_windows={fast: [2, 10], slow: [12, 19]}",
]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--short", action="store_true")
    parser.add_argument("--plot", action="store_true")
    args = parser.parse_args()

    sc = load_scenario("paper", SHORT if args.short else None)
    result = build(sc).run()
    metrics = conclude(sc, compute_metrics(result.record, result.columns, sc, result.counters,
                                           result.wall_s))
    e = sc.estimation
    print(f"{sc.name}: {sc.duration:g} s simulated in {result.wall_s:.2f} s, estimators "
          f"{e.flexible.method} / {e.inertial.method} in front")
    print(summary_table(metrics))
    if args.plot:
        from mmtele.runs import write_report

        out = Path("runs") / "quickstart"
        out.mkdir(parents=True, exist_ok=True)
        print(write_report(out, result.record, result.columns, sc, metrics))


if __name__ == "__main__":
    main()
