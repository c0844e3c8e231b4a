"""A ROS 2 bag (MCAP storage, via rosbags) that survives being cut short.

rosbag2 writes a bag's ``metadata.yaml`` when it closes, and an MCAP file's index and footer when
it closes too: a process killed mid-run leaves neither, and neither rosbags nor the ``mcap``
reader opens the result. This recorder therefore splits the bag as ``ros2 bag record
--max-bag-duration`` does, into one file per ``split`` seconds of message time: each file is
written by rosbags' own writer in a private folder, closed complete, moved into the bag, and
``metadata.yaml`` is rewritten (atomically, by rename) to list every closed file. A kill loses at
most the file still open: one ``split`` period, a second by default (a file closed and moved
before the metadata's rewrite is still in the folder, and :mod:`mmtele.bag.reader` reads it).
Each file compresses its chunks with zstd (MCAP's own chunk compression, which every MCAP reader
undoes). MCAP also keeps a message index, 16 uncompressed bytes per message, which rosbags'
reader needs to find a topic's messages; so the bag's size follows its message count, and the
estimates publish as the robot side sends them and the sequence numbers when they change
(:attr:`mmtele.bag.messages.Topic.publish`). ``docs/files.md`` gives the sizes. The bag's
``custom_data`` carries the scenario that made it, so :mod:`mmtele.replay.replayer` can rebuild the
robot side.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from mmtele.bag.messages import SENT_COLUMN, TOPICS, BagError, Layout, published, typestore


class BagRecorder:
    """Write a run's record, a block of ticks at a time, into a split ROS 2 bag at ``path``."""

    def __init__(self, path: Path, dt: float, split: float = 1.0,
                 custom_data: dict[str, str] | None = None) -> None:
        self.path = Path(path)
        if self.path.exists():
            raise BagError(f"bag {str(self.path)!r} exists already; not overwriting")
        try:
            self.path.mkdir(parents=True)
        except OSError as exc:
            raise BagError(f"cannot create bag {str(self.path)!r}: {exc.strerror}") from None
        self.ts = typestore()
        self.layouts = [Layout(self.ts, t) for t in TOPICS]
        self.dt = dt
        self.split_ticks = max(1, int(round(split / dt)))
        self.custom_data = dict(custom_data or {})
        self.files: list[dict[str, Any]] = []
        self.topic_counts = {t.name: 0 for t in TOPICS}
        self.start_ns: int | None = None
        self.end_ns = 0
        self.meta_topics: list[dict[str, Any]] = []

    def write_rows(self, k0: int, rows: NDArray[np.float64], columns: tuple[str, ...]) -> None:
        """Record ticks ``k0 .. k0 + len(rows) - 1`` (rows of the run's record); each
        ``split``-long stretch of ticks becomes one closed file."""
        index = {c: i for i, c in enumerate(columns)}
        k = k0
        while k < k0 + rows.shape[0]:
            seg = k // self.split_ticks
            k_end = min(k0 + rows.shape[0], (seg + 1) * self.split_ticks)
            self._segment(seg, k, rows[k - k0:k_end - k0], index)
            k = k_end

    def _segment(self, seg: int, k0: int, rows: NDArray[np.float64],
                 index: dict[str, int]) -> None:
        from rosbags.rosbag2 import CompressionFormat, CompressionMode, StoragePlugin, Writer

        n = rows.shape[0]
        stamps = np.rint((k0 + np.arange(n)) * self.dt * 1e9).astype(np.int64)
        tmp = self.path / f".segment-{seg}-{k0}"
        shutil.rmtree(tmp, ignore_errors=True)
        writer = Writer(tmp, version=9, storage_plugin=StoragePlugin.MCAP)
        # MCAP's own chunk compression: each file stays a plain .mcap any MCAP reader opens
        writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
        writer.open()
        conns, encoded, sends = [], [], []
        for topic, layout in zip(TOPICS, self.layouts, strict=True):
            conns.append(writer.add_connection(topic.name, topic.msgtype, typestore=self.ts))
            values = [rows[:, index[c]] if c else None for c in topic.columns]
            encoded.append(layout.encode(stamps, values))
            sends.append(published(topic, values, rows[:, index[SENT_COLUMN]]))
        counts = [int(s.sum()) for s in sends]
        due = np.column_stack(sends)
        for i in range(n):  # tick by tick, every topic that publishes: the file in time order
            stamp = int(stamps[i])
            for j in np.flatnonzero(due[i]):
                writer.write(conns[j], stamp, encoded[j][i].tobytes())
        writer.close()
        name = f"{self.path.name}_{len(self.files):05d}.mcap"
        os.replace(next(tmp.glob("*.mcap")), self.path / name)
        shutil.rmtree(tmp, ignore_errors=True)
        if not self.meta_topics:
            self.meta_topics = _topic_metadata(writer)
        self.files.append({"path": name,
                           "starting_time": {"nanoseconds_since_epoch": int(stamps[0])},
                           "duration": {"nanoseconds": int(stamps[-1] - stamps[0])},
                           "message_count": sum(counts)})
        for topic, count in zip(TOPICS, counts, strict=True):
            self.topic_counts[topic.name] += count
        self.start_ns = int(stamps[0]) if self.start_ns is None else self.start_ns
        self.end_ns = int(stamps[-1])
        self._write_metadata()

    def _write_metadata(self) -> None:
        from ruamel.yaml import YAML

        start = self.start_ns or 0
        info = {
            "version": 9,
            "storage_identifier": "mcap",
            "relative_file_paths": [f["path"] for f in self.files],
            "duration": {"nanoseconds": self.end_ns - start},
            "starting_time": {"nanoseconds_since_epoch": start},
            "message_count": sum(self.topic_counts.values()),
            "topics_with_message_count": [
                {"topic_metadata": meta, "message_count": self.topic_counts[meta["name"]]}
                for meta in self.meta_topics],
            "compression_format": "",
            "compression_mode": "",
            "files": self.files,
            "custom_data": self.custom_data or None,
            "ros_distro": "rosbags",
        }
        yaml = YAML(typ="safe")
        yaml.default_flow_style = False
        tmp = self.path / "metadata.yaml.tmp"
        with tmp.open("w", encoding="utf-8") as fh:
            yaml.dump({"rosbag2_bagfile_information": info}, fh)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, self.path / "metadata.yaml")


def _topic_metadata(writer: Any) -> list[dict[str, Any]]:
    """The per-topic metadata rosbags wrote for a segment (its QoS and type hashes)."""
    from rosbags.rosbag2.metadata import dump_qos_v9

    return [{"name": c.topic, "type": c.msgtype,
             "serialization_format": c.ext.serialization_format,
             "offered_qos_profiles": dump_qos_v9(c.ext.offered_qos_profiles),
             "type_description_hash": c.digest} for c in writer.connections]

