"""The recording's topics and their ROS 2 message types, with a vectorised CDR encoder and decoder.

A run records every tick on each topic: 150 s at 1 kHz is about 1.6 million messages. rosbags
builds and serialises one message in about 11 µs from Python, so a run's bag would take longer
to write than the run itself takes to simulate. Every message the project writes has a fixed
layout (its frame id and joint names never change), so each topic's CDR bytes are a template with
the stamp and the float64 fields at fixed offsets: the template is serialised once *by rosbags*
with sentinel values, the offsets are found from the sentinels, and a whole column of messages is
then written or read with one numpy structured array. ``tests/test_bag.py`` checks the result
against ``Typestore.serialize_cdr`` / ``deserialize_cdr`` byte for byte. Messages of any other
layout (a user's bag) are read with rosbags' own deserialiser.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from mmtele.errors import BagError


def typestore() -> Any:
    """The ROS 2 Humble typestore of rosbags (the ``bag`` extra)."""
    try:
        from rosbags.typesys import Stores, get_typestore
    except ImportError:
        raise BagError("bags need the rosbags package: pip install 'mmtele[bag]'") from None
    return get_typestore(Stores.ROS2_HUMBLE)


@dataclass(frozen=True)
class Topic:
    """One recorded topic: its name, message type, frame, and the record columns it carries in
    the order of the message's float64 fields (None: a field left at zero)."""

    name: str
    msgtype: str
    frame_id: str
    columns: tuple[str | None, ...]
    joints: tuple[str, ...] = ()
    publish: Literal["tick", "change", "sent"] = "tick"
    """When a message goes out: ``tick``, every tick (a sensor's sample, the device's state);
    ``change``, on a tick whose values differ from the last message's (a held value: a sequence
    number); ``sent``, on the ticks the robot side sent a parameter packet (the estimates as
    sent, and the packet's number). A held topic also publishes on the first tick of every file
    of the bag."""


_Q_ID = (None, None, None, None)  # orientation, filled with the identity below
INT64 = "std_msgs/msg/Int64"  # a header-less integer message: the column's value, -1 for NaN
TOPICS: tuple[Topic, ...] = (
    # the device (the thesis's /omega_x node)
    Topic("/omega_x/pose", "geometry_msgs/msg/PoseStamped", "omega_base",
          ("p_hand_x_dev", "p_hand_y_dev", "p_hand_z_dev", *_Q_ID)),
    Topic("/omega_x/twist", "geometry_msgs/msg/TwistStamped", "omega_base",
          ("v_hand_x_dev", "v_hand_y_dev", "v_hand_z_dev", None, None, None)),
    Topic("/omega_x/gripper", "sensor_msgs/msg/JointState", "omega_base",
          ("w_grip_dev", "wdot_grip_dev"), joints=("gripper_width",)),
    Topic("/omega_x/wrench", "geometry_msgs/msg/WrenchStamped", "omega_base",
          ("f_hand_x_render", "f_hand_y_render", "f_hand_z_render", None, None, None)),
    Topic("/omega_x/gripper_wrench", "geometry_msgs/msg/WrenchStamped", "omega_gripper",
          ("F_finger_render", None, None, None, None, None)),
    # the robot side's measurements (the thesis's /omega_passive_node and force sensor)
    Topic("/omega_passive_node/pose", "geometry_msgs/msg/PoseStamped", "panda_link0",
          ("p_ee_x_meas", "p_ee_y_meas", "p_ee_z_meas", *_Q_ID)),
    Topic("/omega_passive_node/twist", "geometry_msgs/msg/TwistStamped", "panda_link0",
          ("v_ee_x_meas", "v_ee_y_meas", "v_ee_z_meas", None, None, None)),
    Topic("/omega_passive_node/wrench", "geometry_msgs/msg/WrenchStamped", "panda_link0",
          ("f_wrist_x_meas", "f_wrist_y_meas", "f_wrist_z_meas", None, None, None)),
    Topic("/force_sensor_ros/Force", "geometry_msgs/msg/WrenchStamped", "panda_leftfinger",
          (None, "F1_meas", None, None, None, None)),
    Topic("/franka_gripper/joint_states", "sensor_msgs/msg/JointState", "panda_hand",
          ("w_meas",), joints=("gripper_width",)),
    # the estimators
    Topic("/flexible_estimator/theta_f", "geometry_msgs/msg/Vector3Stamped", "panda_hand",
          ("K_hat", "B_hat", "n_hat"), publish="sent"),
    Topic("/inertial_estimator/theta_i", "geometry_msgs/msg/Vector3Stamped", "panda_link0",
          ("m_x_hat", "m_y_hat", "m_z_hat"), publish="sent"),
    # the link's sequence numbers, -1 for none (ROS 2 headers carry no sequence number)
    Topic("/omega_x/command_seq", INT64, "", ("seq_cmd_tx",), publish="change"),
    Topic("/omega_passive_node/command_seq", INT64, "", ("seq_cmd_rx",), publish="change"),
    Topic("/omega_passive_node/param_seq", INT64, "", ("seq_param_tx",), publish="sent"),
    Topic("/omega_x/param_seq", INT64, "", ("seq_param_rx",), publish="change"),
)
"""Topic names echo the thesis's node graph (its Appendix D): ``/omega_x`` (the device),
``/omega_passive_node`` (the robot's tracking controller and its end-effector state),
``/force_sensor_ros/Force`` (the finger force), ``/flexible_estimator/theta_f`` (K, B, n) and
``/inertial_estimator/theta_i`` (the mass per axis). The finger force is along the closing axis
(y) of the finger's frame; the gripper widths are JointState positions (and the device's rate its
velocity). The ``*_seq`` topics (``std_msgs/msg/Int64``) give the link's sequence numbers: the
command the operator side sent (``/omega_x/command_seq``) and the one the robot side follows
(``/omega_passive_node/command_seq``), the parameter packet the robot side sent
(``/omega_passive_node/param_seq``) and the one the operator side renders from
(``/omega_x/param_seq``); -1 means none yet.

Sensors and the device publish every tick. The estimates publish as the robot side sends them,
on each tick it sends a parameter packet (100 Hz by default), with the packet's number on
``/omega_passive_node/param_seq``; the received packet's number and the commands' numbers are
held values and publish when they change (:attr:`Topic.publish`). A reader holds each one until
its next message; every tick's estimate is in the run's ``timeseries.parquet``. Each file of a
bag repeats every held value on its first tick, so that a file read alone (or a bag with a
damaged file) still knows them."""

TOPIC_BY_NAME = {t.name: t for t in TOPICS}


SENT_COLUMN = "seq_param_tx"
"""The column whose ticks (not -1 or NaN) are the ones the robot side sent a packet on."""


def published(topic: Topic, values: list[NDArray[np.float64] | None],
              sent: NDArray[np.float64]) -> NDArray[np.bool_]:
    """The ticks of one file on which ``topic`` publishes, from its columns' ``values`` there
    (None: a field left at its default) and the :data:`SENT_COLUMN`'s ``sent``; a held topic
    publishes on the file's first tick too."""
    cols = [v for v in values if v is not None]
    n = sent.shape[0]
    if topic.publish == "tick" or not cols:
        return np.ones(n, bool)
    if topic.publish == "sent":
        out = np.isfinite(sent) & (sent != -1.0)
    else:  # change, compared bit for bit: NaN is a value like any other
        bits = np.column_stack([np.ascontiguousarray(v, np.float64).view(np.int64)
                                for v in cols])
        out = np.ones(n, bool)
        out[1:] = np.any(bits[1:] != bits[:-1], axis=1)
    if n:
        out[0] = True
    return out
_SENTINEL = 1.2345678901234567e300


def _example(ts: Any, topic: Topic, values: list[float], sec: int, nsec: int) -> Any:
    T = ts.types
    if topic.msgtype == INT64:
        return T[INT64](data=int(values[0]))
    header = T["std_msgs/msg/Header"](stamp=T["builtin_interfaces/msg/Time"](sec=sec,
                                                                             nanosec=nsec),
                                      frame_id=topic.frame_id)
    if topic.msgtype == "sensor_msgs/msg/JointState":
        pos = np.array(values[:1])
        vel = np.array(values[1:2]) if len(values) > 1 else np.array([], float)
        return T[topic.msgtype](header=header, name=list(topic.joints), position=pos,
                                velocity=vel, effort=np.array([], float))
    V3 = T["geometry_msgs/msg/Vector3"]
    if topic.msgtype == "geometry_msgs/msg/PoseStamped":
        P = T["geometry_msgs/msg/Point"](x=values[0], y=values[1], z=values[2])
        Q = T["geometry_msgs/msg/Quaternion"](x=values[3], y=values[4], z=values[5], w=values[6])
        return T[topic.msgtype](header=header, pose=T["geometry_msgs/msg/Pose"](position=P,
                                                                               orientation=Q))
    if topic.msgtype == "geometry_msgs/msg/TwistStamped":
        return T[topic.msgtype](header=header, twist=T["geometry_msgs/msg/Twist"](
            linear=V3(x=values[0], y=values[1], z=values[2]),
            angular=V3(x=values[3], y=values[4], z=values[5])))
    if topic.msgtype == "geometry_msgs/msg/WrenchStamped":
        return T[topic.msgtype](header=header, wrench=T["geometry_msgs/msg/Wrench"](
            force=V3(x=values[0], y=values[1], z=values[2]),
            torque=V3(x=values[3], y=values[4], z=values[5])))
    if topic.msgtype == "geometry_msgs/msg/Vector3Stamped":
        return T[topic.msgtype](header=header, vector=V3(x=values[0], y=values[1], z=values[2]))
    raise BagError(f"no template for {topic.msgtype}")


class Layout:
    """A topic's CDR template and the offsets of its stamp and float64 fields."""

    def __init__(self, ts: Any, topic: Topic) -> None:
        n = len(topic.columns)
        self.topic = topic
        self.stamped = topic.msgtype != INT64
        if not self.stamped:
            self._int_layout(ts, topic)
            return
        sentinels = [_SENTINEL * (1.0 + 1e-3 * i) for i in range(n)]
        raw = bytes(ts.serialize_cdr(_example(ts, topic, sentinels, 0x12345678, 0x2345678),
                                     topic.msgtype))
        self.size = len(raw)
        offsets = [raw.find(struct.pack("<d", s)) for s in sentinels]
        sec_off = raw.find(struct.pack("<i", 0x12345678))
        if min(offsets) < 0 or sec_off < 0:
            raise BagError(f"cannot lay out {topic.msgtype}")
        names = ["sec", "nsec", *[f"f{i}" for i in range(n)]]
        self.dtype = np.dtype({"names": names, "formats": ["<i4", "<u4"] + ["<f8"] * n,
                               "offsets": [sec_off, sec_off + 4, *offsets],
                               "itemsize": self.size})
        defaults = [1.0 if topic.msgtype.endswith("PoseStamped") and i == 6 else 0.0
                    for i in range(n)]  # the identity quaternion's w
        base = np.frombuffer(bytes(ts.serialize_cdr(_example(ts, topic, defaults, 0, 0),
                                                    topic.msgtype)), np.uint8)
        self.template = base.copy()
        self.defaults = defaults

    def _int_layout(self, ts: Any, topic: Topic) -> None:
        sentinel = 0x123456789ABCDEF
        raw = bytes(ts.serialize_cdr(_example(ts, topic, [sentinel], 0, 0), topic.msgtype))
        off = raw.find(struct.pack("<q", sentinel))
        if off < 0:
            raise BagError(f"cannot lay out {topic.msgtype}")
        self.size = len(raw)
        self.dtype = np.dtype({"names": ["f0"], "formats": ["<i8"], "offsets": [off],
                               "itemsize": self.size})
        self.defaults = [-1.0]
        self.template = np.frombuffer(bytes(ts.serialize_cdr(_example(ts, topic, [-1], 0, 0),
                                                             topic.msgtype)), np.uint8).copy()

    def encode(self, stamps_ns: NDArray[np.int64],
               values: list[NDArray[np.float64] | None]) -> NDArray[np.uint8]:
        """``(N, size)`` bytes of N messages: the stamps [ns] and a column per float64 field
        (None: the field's default)."""
        n = stamps_ns.shape[0]
        arr = np.empty(n, self.dtype)
        arr.view(np.uint8).reshape(n, self.size)[:] = self.template
        if not self.stamped:  # the stamp is the bag's; NaN is -1
            v0 = values[0]
            if v0 is not None:
                arr["f0"] = np.where(np.isfinite(v0), v0, -1.0).astype(np.int64)
            return arr.view(np.uint8).reshape(n, self.size)
        arr["sec"] = stamps_ns // 1_000_000_000
        arr["nsec"] = stamps_ns % 1_000_000_000
        for i, v in enumerate(values):
            if v is not None:
                arr[f"f{i}"] = v
        return arr.view(np.uint8).reshape(n, self.size)

    def decode(self, raw: list[bytes]) -> tuple[NDArray[np.int64], NDArray[np.float64]] | None:
        """Stamps [ns] and ``(N, fields)`` values of messages in this exact layout, or None if
        any message is not (it came from elsewhere: use rosbags' deserialiser)."""
        if any(len(r) != self.size for r in raw):
            return None
        arr = np.frombuffer(b"".join(raw), self.dtype)
        if not self.stamped:  # no stamp in the message: -1 for each
            stamps = np.full(arr.shape[0], -1, dtype=np.int64)
            values = arr["f0"].astype(float).reshape(-1, 1)
        else:
            stamps = arr["sec"].astype(np.int64) * 1_000_000_000 + arr["nsec"]
            values = np.column_stack([arr[f"f{i}"] for i in range(len(self.topic.columns))])
        fixed = np.ones(self.size, bool)
        for name in self.dtype.names or ():
            off = self.dtype.fields[name][1]  # type: ignore[index]
            fixed[off:off + self.dtype.fields[name][0].itemsize] = False  # type: ignore[index]
        body = arr.view(np.uint8).reshape(len(raw), self.size)
        if not np.all(body[:, fixed] == self.template[fixed]):
            return None
        return stamps, values


def generic_values(ts: Any, msgtype: str, raw: bytes) -> tuple[int, list[float]]:
    """Stamp [ns] and the float64 fields (in :class:`Topic` order) of any message of the
    supported types, through rosbags' deserialiser."""
    m = ts.deserialize_cdr(raw, msgtype)
    stamp = int(m.header.stamp.sec) * 1_000_000_000 + int(m.header.stamp.nanosec)
    if msgtype == "sensor_msgs/msg/JointState":
        pos = list(m.position)
        vel = list(m.velocity)
        return stamp, [float(sum(pos)) if pos else float("nan"),
                       float(sum(vel)) if vel else float("nan")]
    if msgtype == "geometry_msgs/msg/PoseStamped":
        p, q = m.pose.position, m.pose.orientation
        return stamp, [p.x, p.y, p.z, q.x, q.y, q.z, q.w]
    if msgtype == "geometry_msgs/msg/TwistStamped":
        a, b = m.twist.linear, m.twist.angular
        return stamp, [a.x, a.y, a.z, b.x, b.y, b.z]
    if msgtype == "geometry_msgs/msg/WrenchStamped":
        a, b = m.wrench.force, m.wrench.torque
        return stamp, [a.x, a.y, a.z, b.x, b.y, b.z]
    if msgtype == "geometry_msgs/msg/Vector3Stamped":
        v = m.vector
        return stamp, [v.x, v.y, v.z]
    raise BagError(f"unsupported message type {msgtype}")
