"""mmtele from Python, as a notebook would use it: run, read, replay (:mod:`mmtele.api`).

    python examples/api_tour.py                  # a 20 s thesis run into runs/api-tour/
    python examples/api_tour.py --duration 4     # shorter (what the tests run)

Prints the run's headline figures from its metrics, the finger force and the stiffness estimate
over the last seconds from its time series, and the same estimate once the run's record has been
replayed through the estimators again.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from mmtele import api


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=20.0, help="simulated seconds")
    parser.add_argument("--out", type=Path, default=Path("runs") / "api-tour",
                        help="where the run and its replay go")
    args = parser.parse_args(argv)

    run = api.run("paper", {"duration": args.duration}, out=args.out / "run", force=True,
                  report=False)
    print(run)
    flex, mass = run.metrics["flexible"], run.metrics["inertial"]["x"]["mass_final_kg"]
    print(f"final estimates: K {flex['K_final']:.1f}, n {flex['n_final']:.3f}, m {mass:.4f} kg "
          f"(the object's truth: {run.metrics['truth_final']})")

    start = max(0.0, args.duration - 1.0)
    ts = run.series(["F1_meas", "K_hat"], start=start)  # a NumPy structured array
    print(f"{ts.size} ticks from {ts['t'][0]:.3f} s: finger force mean "
          f"{np.nanmean(ts['F1_meas']):.3f} {run.units['F1_meas']}, K_hat {ts['K_hat'][-1]:.1f}")
    df = run.dataframe(["F1_meas", "K_hat"], start=start)  # the same as pandas
    print(df.describe().loc[["mean", "std"]].to_string())

    again = api.replay(run.path, out=args.out / "replay", force=True, report=False)
    print(f"replayed: K {again.metrics['flexible']['K_final']:.1f} (the run's own "
          f"{flex['K_final']:.1f})")


if __name__ == "__main__":
    main()
