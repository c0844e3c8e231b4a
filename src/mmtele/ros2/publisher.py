"""A live side's record on ROS 2 topics, as the bag names them, for RViz, PlotJuggler, Foxglove.

Each ``period`` ticks the side's newest record row goes out on the topics of
:data:`mmtele.bag.messages.TOPICS` that the side fills: the operator side's ``/omega_x/...``,
the robot side's ``/omega_passive_node/...``, ``/force_sensor_ros/Force``,
``/franka_gripper/joint_states`` and the estimators' topics. A message is laid out by the bag's
own encoder (:class:`mmtele.bag.messages.Layout`, checked against rosbags byte for byte) and
written with ROS 2's default QoS, stamped with the side's own clock (its tick times the period,
from the side's start).

**Why the bytes are written as they are.** ``DataWriter.write`` serialises a message object in
Python (37 us for a ``WrenchStamped`` here), and making that object from the bag's bytes costs
as much again (42 us): 1.4 ms for the robot side's nine topics, every 20 ms, in the side's loop.
The bag's encoder already has the message's exact CDR bytes, so they go to Cyclone DDS's own
write call (``ddspy_write``, the one ``DataWriter.write`` makes after serialising), 3 us each;
``tests/test_ros2.py`` reads them back through a DDS reader and through rosbags. If a Cyclone
DDS release moves that call, the public path is taken instead.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from mmtele.bag.messages import TOPICS, Layout, Topic, typestore
from mmtele.ros2.domain import dds_topic, default_qos
from mmtele.ros2.types import dds_type


def side_topics(side: str) -> tuple[Topic, ...]:
    """The bag's topics the ``side`` (``operator`` or ``robot``) fills."""
    return tuple(t for t in TOPICS if t.name.startswith("/omega_x/") == (side == "operator"))


class RecordPublisher:
    """The record columns ``columns`` of a side, row by row, on its topics."""

    def __init__(self, dp: Any, side: str, columns: tuple[str, ...], rate: float = 50.0,
                 tick: float = 1e-3) -> None:
        from cyclonedds.pub import DataWriter
        from cyclonedds.topic import Topic as DdsTopic

        ts = typestore()
        index = {c: i for i, c in enumerate(columns)}
        self.period = max(1, int(round(1.0 / (rate * tick))))
        self.tick = tick
        qos = default_qos()
        self._out: list[Any] = []
        for t in side_topics(side):
            cls = dds_type(t.msgtype)
            writer: Any = DataWriter(dp, DdsTopic(dp, dds_topic(t.name), cls, qos=qos),
                                     qos=qos)
            cols = [index[c] if c else None for c in t.columns]
            layout = Layout(ts, t)
            buf = np.empty(1, layout.dtype)  # the message's bytes, its template filled in
            buf.view(np.uint8)[:] = layout.template
            self._out.append((layout, cls, writer, cols, buf))
        self.sent = 0
        try:
            from cyclonedds._clayer import ddspy_write
        except ImportError:  # another release: the public path (deserialise, write)
            ddspy_write = None
        self._raw = ddspy_write

    def due(self, k: int) -> bool:
        return k % self.period == 0

    def publish(self, k: int, row: NDArray[np.float64]) -> None:
        """Tick ``k``'s record ``row`` on every topic."""
        ns = int(round(k * self.tick * 1e9))
        for layout, cls, writer, cols, buf in self._out:
            m = buf[0]
            if layout.stamped:
                m["sec"], m["nsec"] = ns // 1_000_000_000, ns % 1_000_000_000
                for i, c in enumerate(cols):
                    if c is not None:
                        m[f"f{i}"] = row[c]
            elif cols[0] is not None:  # an integer: the column's value, -1 for NaN
                v = row[cols[0]]
                m["f0"] = int(v) if np.isfinite(v) else -1
            data = buf.tobytes()
            if self._raw is not None:
                self._raw(writer._ref, data)
            else:
                writer.write(cls.deserialize(data))
            self.sent += 1


__all__ = ["RecordPublisher", "side_topics"]
