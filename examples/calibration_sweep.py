"""The sweeps behind the calibration of ``paper.yaml`` (docs/calibration.md).

Each row reruns the paper scenario with one setting changed and prints the thesis's figures
(mean tracking error against the filtered measurement, x axis) beside the thesis's own.

    python examples/calibration_sweep.py
"""

from __future__ import annotations

from mmtele.analysis.summary import compute_metrics
from mmtele.scenario import load_scenario
from mmtele.simulation import build

MOTION = ("operator.motion=[{{start: 20, duration: 25, frequency: 0.5, amplitude: [0.075, 0.075], "
          "phase: [0, 1.5708]}}, {{start: 60, duration: 80, frequency: {f}, "
          "amplitude: [0.075, 0.075], phase: [0, 1.5708]}}]")

ROWS: list[tuple[str, list[str]]] = [
    ("paper.yaml as shipped", []),
    *[(f"wrist noise {s} N", [f"sensors.wrist_wrench.noise=[{s}, {s}, {s}]"])
      for s in (0.01, 0.02, 0.05)],
    *[(f"slow band at {f} Hz", [MOTION.format(f=f)]) for f in (0.08, 0.16)],
    ("force through 1 low-pass stage", ["signals.force_stages=1"]),
    ("wrist bias (0.01, -0.01, 0) N", ["sensors.wrist_wrench.bias=[0.01, -0.01, 0.0]"]),
    *[(f"flexible forgetting {lam}", [f"estimation.flexible.forgetting={lam}"])
      for lam in (0.999, 0.9999)],
]


def main() -> None:
    print(f"{'setting':34s}{'inertial fast':>14s}{'inertial slow':>14s}{'K range, slow band':>26s}")
    print(f"{'thesis':34s}{2.1:13.2f}%{20.41:13.2f}%{'never settled':>26s}")
    for label, overrides in ROWS:
        sc = load_scenario("paper", overrides)
        r = build(sc).run()
        m = compute_metrics(r.record, r.columns, sc)
        h = m["headline"]
        lo, hi = m["flexible"]["slow"]["K_range"]
        print(f"{label:34s}{h['inertial_error_fast_pct']:13.2f}%"
              f"{h['inertial_error_slow_pct']:13.2f}%{f'{lo:.2g} to {hi:.2g}':>26s}")


if __name__ == "__main__":
    main()
