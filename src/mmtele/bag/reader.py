"""A bag's measurements as the robot side's inputs: read, mapped and put on the tick grid.

``mmtele replay BAG`` reads the measurements the robot side would have read from a ROS 2 bag
(this project's, or a user's with ``--topic`` mapping its names onto ours), puts them on the
scenario's tick grid here, and runs them through the robot side (:mod:`mmtele.replay.replayer`).

Resampling: at tick ``k`` (time ``t0 + k h``) each channel holds its newest message stamped at or
before that time (zero-order hold; a channel with nothing yet is NaN, which the robot side's input
gate counts and holds over). A bag recorded by this project has one message per tick on every
sensor's topic, so the replay sees the same samples as the run did and its estimates equal the
run's to the last bit (``tests/test_bag.py``).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from mmtele.bag.messages import TOPIC_BY_NAME, BagError, Layout, generic_values, typestore
from mmtele.seam import N_SENSOR, S_F1, S_F_WRIST, S_P, S_V, S_W

# the robot side's inputs: (our topic, field index in the Topic's columns, sensor channel)
INPUTS: tuple[tuple[str, int, int], ...] = (
    ("/force_sensor_ros/Force", 1, S_F1),
    ("/franka_gripper/joint_states", 0, S_W),
    *((("/omega_passive_node/pose", i, S_P + i)) for i in range(3)),
    *((("/omega_passive_node/twist", i, S_V + i)) for i in range(3)),
    *((("/omega_passive_node/wrench", i, S_F_WRIST + i)) for i in range(3)),
)
AXES = {"x": 0, "y": 1, "z": 2}


def parse_topic_map(items: Sequence[str]) -> dict[str, str]:
    """``OURS=THEIRS`` pairs (``--topic``) into a mapping; our names are checked."""
    out: dict[str, str] = {}
    for item in items:
        ours, sep, theirs = item.partition("=")
        if not sep or not theirs:
            raise BagError(f"--topic {item!r}: expected OURS=THEIRS, e.g. "
                           "/force_sensor_ros/Force=/my_robot/finger_wrench")
        if ours not in TOPIC_BY_NAME:
            raise BagError(f"--topic {item!r}: {ours!r} is not one of ours: "
                           f"{', '.join(sorted(TOPIC_BY_NAME))}")
        out[ours] = theirs
    return out


def read_bag(path: Path, topic_map: dict[str, str] | None = None, finger_axis: str = "y"
             ) -> tuple[dict[str, tuple[NDArray[np.int64], NDArray[np.float64]]], dict[str, Any],
                        list[str]]:
    """Every robot-side input topic of a bag: ``{our name: (stamps [ns], values (N, fields))}``,
    the bag's custom data, and the files skipped. The finger force is taken along
    ``finger_axis`` of its wrench.

    A bag whose files rosbags cannot read together (one damaged, or one a kill left out of
    ``metadata.yaml``) is read file by file with the ``mcap`` reader instead: each damaged file
    is skipped with a warning that names it, and the rest replays."""
    try:
        from rosbags.highlevel import AnyReader
    except ImportError:
        raise BagError("bags need the rosbags package: pip install 'mmtele[bag]'") from None
    path = Path(path)
    if not path.exists():
        raise BagError(f"bag {str(path)!r} does not exist")
    names = {t: t for t, _, _ in INPUTS}
    names.update(topic_map or {})
    ts = typestore()
    custom: dict[str, Any] = {}
    listed = _listed_files(path)
    on_disk = sorted(p.name for p in path.glob("*.mcap"))
    unlisted = set(on_disk) - set(listed or ())  # a file a kill closed but did not list
    if listed is not None and not unlisted:
        try:
            with AnyReader([path]) as reader:
                custom = dict(getattr(reader, "custom_data", None) or {})
                for bag_reader in getattr(reader, "readers", []):
                    custom.update(getattr(bag_reader, "custom_data", None) or {})
                by_topic = {c.topic: (c.msgtype, c) for c in reader.connections}
                raw_of = {theirs: [bytes(r) for _, _, r in reader.messages(connections=[c])]
                          for theirs, (_, c) in by_topic.items()
                          if theirs in names.values()}
                types = {t: m for t, (m, _) in by_topic.items()}
                return _decode(path, ts, names, types, raw_of, finger_axis), custom, []
        except BagError:
            raise
        except Exception:  # noqa: BLE001 - rosbags' own errors: read file by file below
            pass
    types, raw_of, skipped = _salvage(path, on_disk, names)
    if not raw_of:
        raise BagError(f"cannot read bag {str(path)!r}: none of its {len(on_disk)} MCAP files "
                       "is readable")
    return _decode(path, ts, names, types, raw_of, finger_axis), custom, skipped


def _listed_files(path: Path) -> list[str] | None:
    import yaml

    try:
        meta = yaml.safe_load((path / "metadata.yaml").read_text(encoding="utf-8"))
        info = meta["rosbag2_bagfile_information"]
        return [str(p) for p in info["relative_file_paths"]]
    except Exception:  # noqa: BLE001 - no usable metadata: read the files on disk
        return None


def _salvage(path: Path, files: list[str], names: dict[str, str]) -> tuple[
        dict[str, str], dict[str, list[bytes]], list[str]]:
    """Each MCAP file on its own, in name (time) order; the unreadable ones skipped."""
    import warnings

    from mcap.reader import make_reader

    wanted = set(names.values())
    types: dict[str, str] = {}
    raw_of: dict[str, list[bytes]] = {}
    skipped = []
    for name in files:
        got: dict[str, list[bytes]] = {}
        try:
            with (path / name).open("rb") as fh:
                for schema, channel, message in make_reader(fh).iter_messages(
                        topics=sorted(wanted)):
                    types[channel.topic] = schema.name if schema is not None else ""
                    got.setdefault(channel.topic, []).append(bytes(message.data))
        except Exception as exc:  # noqa: BLE001 - a damaged file: skip it, say so
            warnings.warn(f"bag {str(path)!r}: skipped the damaged file {name} "
                          f"({type(exc).__name__})", stacklevel=2)
            skipped.append(name)
            continue
        for topic, raw in got.items():
            raw_of.setdefault(topic, []).extend(raw)
    return types, raw_of, skipped


def _decode(path: Path, ts: Any, names: dict[str, str], types: dict[str, str],
            raw_of: dict[str, list[bytes]], finger_axis: str
            ) -> dict[str, tuple[NDArray[np.int64], NDArray[np.float64]]]:
    out: dict[str, tuple[NDArray[np.int64], NDArray[np.float64]]] = {}
    for ours in dict.fromkeys(t for t, _, _ in INPUTS):
        theirs = names[ours]
        if theirs not in types:
            raise BagError(f"bag {str(path)!r} has no topic {theirs!r} (for {ours}); "
                           f"it has: {', '.join(sorted(types))}; map it with "
                           f"--topic {ours}=NAME")
        raw = raw_of.get(theirs, [])
        topic = TOPIC_BY_NAME[ours]
        if types[theirs] != topic.msgtype:
            raise BagError(f"topic {theirs!r} is {types[theirs]}, expected {topic.msgtype}")
        try:
            fast = Layout(ts, topic).decode(raw) if raw else None
            if fast is None:
                rows = [generic_values(ts, types[theirs], r) for r in raw]
                stamps = np.array([s for s, _ in rows], np.int64)
                values = np.array([v for _, v in rows], float).reshape(len(rows), -1)
            else:
                stamps, values = fast
        except BagError:
            raise
        except Exception as exc:  # noqa: BLE001 - a message that does not decode
            raise BagError(f"bag {str(path)!r}: topic {theirs!r} holds messages that do not "
                           f"decode as {topic.msgtype} ({type(exc).__name__})") from None
        if ours == "/force_sensor_ros/Force" and finger_axis != "y":
            values = values.copy()
            values[:, 1] = values[:, AXES[finger_axis]]
        out[ours] = (stamps, values)
    return out


def resample(topics: dict[str, tuple[NDArray[np.int64], NDArray[np.float64]]], dt: float,
             n_max: int | None = None) -> NDArray[np.float64]:
    """The robot side's inputs on the tick grid from the earliest stamp: ``(N, N_SENSOR)``,
    zero-order hold, NaN before a channel's first message."""
    t0 = min(int(s[0]) for s, _ in topics.values() if s.size)
    t1 = max(int(s[-1]) for s, _ in topics.values() if s.size)
    n = int(np.floor((t1 - t0) / (dt * 1e9) + 1e-6)) + 1
    if n_max is not None:
        n = min(n, n_max)
    grid = t0 + np.rint(np.arange(n) * dt * 1e9).astype(np.int64)
    y = np.full((n, N_SENSOR), np.nan)
    for ours, field, channel in INPUTS:
        stamps, values = topics[ours]
        if stamps.size == 0:
            continue
        order = np.argsort(stamps, kind="stable")
        stamps, col = stamps[order], values[order, field]
        idx = np.searchsorted(stamps, grid, side="right") - 1
        ok = idx >= 0
        y[ok, channel] = col[idx[ok]]
    return y


__all__ = ["INPUTS", "parse_topic_map", "read_bag", "resample"]
