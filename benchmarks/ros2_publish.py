"""What publishing a live side's record on ROS 2 costs its loop, per message, in the same run
two ways:

- **raw**: :class:`mmtele.ros2.publisher.RecordPublisher` as a side runs it, the bag's CDR bytes
  handed to Cyclone DDS's write call;
- **public**: the same publisher through Cyclone DDS's public path, a message object made from
  the bytes (``deserialize``) and written (``DataWriter.write``, which serialises it again).

Both publish the robot side's nine topics to a reader of each on loopback (ROS 2 domain 44),
alternating in blocks so that a pause of the machine falls on both. The figure is the ratio of
their medians, per message.

    python benchmarks/ros2_publish.py [--rows 2000] [--json FILE]
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from mmtele.record import COLUMNS
from mmtele.ros2.domain import participant
from mmtele.ros2.publisher import RecordPublisher


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rows", type=int, default=2000)
    ap.add_argument("--json", type=Path)
    args = ap.parse_args()
    dp = participant(44)
    raw = RecordPublisher(dp, "robot", tuple(COLUMNS))
    public = RecordPublisher(dp, "robot", tuple(COLUMNS))
    public._raw = None  # the public path
    row = np.linspace(0.0, 1.0, len(COLUMNS))
    n_topics = len(raw._out)
    times: dict[str, list[float]] = {"raw": [], "public": []}
    for block in range(args.rows // 100):
        for name, pub in (("raw", raw), ("public", public)):
            t0 = time.perf_counter()
            for k in range(block * 100, block * 100 + 100):
                pub.publish(k, row)
            times[name].append((time.perf_counter() - t0) / (100 * n_topics) * 1e6)
    med = {k: float(np.median(v)) for k, v in times.items()}
    ratio = med["public"] / med["raw"]
    print(f"per message [us], median of {len(times['raw'])} blocks of 100 rows x {n_topics} "
          f"topics: raw {med['raw']:.1f}, public path {med['public']:.1f}; "
          f"public / raw = {ratio:.2f}x")
    if args.json:
        args.json.write_text(json.dumps({"per_message_us": med, "ratio": ratio}, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
