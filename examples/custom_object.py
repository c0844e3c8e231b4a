"""Build a scenario in code: a heavier, stiffer object squeezed through the grip.

Shows the typed scenario (every key validated, units as strings), the identifiability that a
squeezing grip gives the flexible estimator, and how to read any signal of the record.

    python examples/custom_object.py
"""

from __future__ import annotations

import numpy as np

from mmtele.scenario import scenario_from_dict
from mmtele.simulation import build


def main() -> None:
    sc = scenario_from_dict({
        "name": "heavy-squeeze",
        "seed": 3,
        "duration": "90 s",
        "object": {"mass": "600 g", "width": "50 mm",
                   "contact": {"K": 1.2e5, "B": 3.0e4, "n": 1.4}},
        "operator": {
            "hold_width": "44 mm",
            "motion": [{"start": "2 s", "duration": "86 s", "frequency": "0.4 Hz",
                        "amplitude": ["60 mm", "40 mm"], "phase": [0.0, 1.5708]}],
            "grip": [{"start": "2 s", "duration": "86 s", "frequency": "0.3 Hz",
                      "amplitude": "2 mm"}],
        },
        "analysis": {"inertial_windows": {"all": ["5 s", "88 s"]},
                     "flexible_windows": {"all": ["5 s", "88 s"]}},
    })
    result = build(sc).run()
    K, n, m = result.col("K_hat"), result.col("n_hat"), result.col("m_z_hat")
    print(f"K: {K[-1]:.4g} (truth {sc.object.contact.K:.4g})")
    print(f"n: {n[-1]:.4g} (truth {sc.object.contact.n:g})")
    print(f"m (z axis): {m[-1]:.4g} kg (truth {sc.object.mass:g})")
    rel = np.abs(result.col("F1_hat") - result.col("F1_true")) / result.col("F1_true")
    print(f"finger force prediction, median relative error: {100 * np.median(rel):.2f} %")
    print(f"samples clipped by a sensor's range: {result.counters['sensor_saturated']}")


if __name__ == "__main__":
    main()
