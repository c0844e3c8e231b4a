"""A ROS 2 topic as a measurement source: the newest value of one field of its messages.

The Franka Hand measures no finger force; a lab's fingertip force/torque sensor publishes a
``geometry_msgs/msg/WrenchStamped`` on ROS 2. :class:`TopicSource` subscribes to it and keeps the
newest value of one field (``wrench.force.z``), scaled, with its arrival time, counts of the
messages taken and refused. Cyclone DDS calls the reader's listener from its own thread when
samples arrive; the robot side's tick reads :meth:`TopicSource.sample` and never waits.

A message whose field is not finite is refused and counted (the last good value stays). A source
that has nothing newer than ``stale_after`` [s] gives NaN, which the robot side's gate refuses as
it refuses any bad sample (:mod:`mmtele.robot.gate`): the estimators hold their parameters.
"""

from __future__ import annotations

import math
import threading
import time
from typing import Any

from mmtele.ros2.domain import dds_topic, sensor_qos
from mmtele.ros2.types import Ros2Error, dds_type


def _getter(msgtype: str, field: str) -> Any:
    """A function that reads the dotted ``field`` of a message of ``msgtype``, checked now."""
    from mmtele.bag.messages import typestore

    defs = typestore().fielddefs
    from rosbags.interfaces import Nodetype

    t = msgtype
    for part in field.split("."):
        fields = dict(defs[t][1])
        if part not in fields:
            raise Ros2Error(f"{msgtype} has no field {field!r} ({part!r} is not one of "
                            f"{', '.join(fields)})")
        kind, spec = fields[part]
        if kind == Nodetype.NAME:
            t = spec
        elif kind == Nodetype.BASE and spec[0] in ("float64", "float32"):
            t = ""
        else:
            raise Ros2Error(f"{msgtype}.{field} is not a floating-point field")
    if t:
        raise Ros2Error(f"{msgtype}.{field} is a message, not a number: name one of its fields")
    parts = field.split(".")

    def get(m: Any) -> float:
        for p in parts:
            m = getattr(m, p)
        return float(m)
    return get


class TopicSource:
    """The newest ``field`` (times ``scale``) of the messages on ROS 2 topic ``topic``."""

    def __init__(self, dp: Any, topic: str, msgtype: str = "geometry_msgs/msg/WrenchStamped",
                 field: str = "wrench.force.z", scale: float = 1.0,
                 stale_after: float = 0.05) -> None:
        from cyclonedds.core import Listener
        from cyclonedds.sub import DataReader
        from cyclonedds.topic import Topic

        self.name, self.field, self.scale, self.stale_after = topic, field, scale, stale_after
        self._get = _getter(msgtype, field)
        self._lock = threading.Lock()
        self.value = math.nan
        self.arrival = -math.inf  # [s, perf_counter]
        self.stamp = math.nan  # the newest message's header stamp [s]
        self.taken = 0
        self.refused = 0
        qos = sensor_qos()
        self.topic: Any = Topic(dp, dds_topic(topic), dds_type(msgtype), qos=qos)
        self.reader = DataReader(dp, self.topic, qos=qos,
                                 listener=Listener(on_data_available=self._on_data))

    def _on_data(self, reader: Any) -> None:
        for m in reader.take(N=64):
            if type(m).__name__ == "InvalidSample":  # a writer gone (disposed): no data
                continue
            try:
                v = self._get(m) * self.scale
            except (AttributeError, TypeError, ValueError):
                v = math.nan  # an invalid sample (a disposed instance) has no fields
            with self._lock:
                if not math.isfinite(v):
                    self.refused += 1
                    continue
                self.value, self.arrival = v, time.perf_counter()
                stamp = getattr(getattr(m, "header", None), "stamp", None)
                if stamp is not None:
                    self.stamp = stamp.sec + 1e-9 * stamp.nanosec
                self.taken += 1

    def sample(self, now: float | None = None) -> float:
        """The newest value, or NaN if none arrived within ``stale_after`` [s] of ``now``
        [s, perf_counter]."""
        now = time.perf_counter() if now is None else now
        with self._lock:
            return self.value if now - self.arrival <= self.stale_after else math.nan

    def summary(self) -> dict[str, Any]:
        return {"topic": self.name, "field": self.field, "taken": self.taken,
                "refused_not_finite": self.refused}

    def close(self) -> None:
        self.reader.set_listener(None)


__all__ = ["TopicSource"]
