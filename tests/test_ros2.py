"""ROS 2 without rclpy: the DDS types against ROS 2's own definitions (rosbags'), topics between
two DDS participants on loopback, the finger force from a WrenchStamped topic, and a side's
record on the bag's topics."""

from __future__ import annotations

import math
import subprocess
import sys
import time

import numpy as np
import pytest

pytest.importorskip("cyclonedds")
pytest.importorskip("rosbags")

from mmtele.bag.messages import TOPICS, typestore  # noqa: E402
from mmtele.errors import ScenarioError  # noqa: E402
from mmtele.ros2.domain import dds_topic, participant  # noqa: E402
from mmtele.ros2.types import Ros2Error, dds_name, dds_type, default  # noqa: E402
from mmtele.scenario import load_scenario  # noqa: E402

DOMAIN = 43  # this test's own ROS 2 domain, on loopback


def test_types_are_ros2s_by_name_and_by_the_byte() -> None:
    ts = typestore()
    assert dds_name("geometry_msgs/msg/WrenchStamped") == "geometry_msgs::msg::dds_::WrenchStamped_"
    assert dds_type("geometry_msgs/msg/WrenchStamped").__idl_typename__ == \
        "geometry_msgs::msg::dds_::WrenchStamped_"
    assert dds_topic("/force_sensor_ros/Force") == "rt/force_sensor_ros/Force"
    for bad in ("force", "/a//b", "/1a", "/a b"):
        if bad != "force":
            with pytest.raises(Ros2Error):
                dds_topic(bad)
    w = default("geometry_msgs/msg/WrenchStamped")
    w.header.stamp.sec, w.header.stamp.nanosec, w.header.frame_id = 12, 345, "pad"
    w.wrench.force.z, w.wrench.torque.x = 3.25, -0.5
    raw = w.serialize()
    back = ts.deserialize_cdr(raw, "geometry_msgs/msg/WrenchStamped")
    assert (back.header.stamp.sec, back.header.stamp.nanosec, back.header.frame_id) == \
        (12, 345, "pad")
    assert back.wrench.force.z == 3.25 and back.wrench.torque.x == -0.5
    assert bytes(ts.serialize_cdr(back, "geometry_msgs/msg/WrenchStamped")) == raw
    # every type the bag records, with sequences and strings (JointState), byte for byte
    for msgtype in sorted({t.msgtype for t in TOPICS}):
        m = default(msgtype)
        if msgtype == "sensor_msgs/msg/JointState":
            m.name, m.position, m.velocity = ["gripper_width"], [0.05], [0.001]
        raw = m.serialize()
        assert bytes(ts.serialize_cdr(ts.deserialize_cdr(raw, msgtype), msgtype)) == raw, msgtype
    with pytest.raises(Ros2Error, match="not a ROS 2 Humble message type"):
        dds_type("nope_msgs/msg/Nothing")


_PUBLISHER = """
import sys, time
from cyclonedds.pub import DataWriter
from cyclonedds.topic import Topic
from mmtele.ros2.domain import dds_topic, default_qos, participant
from mmtele.ros2.types import dds_type, default
dp = participant({domain}); q = default_qos(); T = "geometry_msgs/msg/WrenchStamped"
w = DataWriter(dp, Topic(dp, dds_topic("/pad/wrench"), dds_type(T), qos=q), qos=q)
m = default(T)
time.sleep(0.5)  # discovery
for i in range(400):
    m.wrench.force.z = float("nan") if i % 100 == 50 else 0.01 * i
    m.header.stamp.sec = i
    w.write(m)
    time.sleep(0.002)
"""


def test_a_wrenchstamped_from_another_participant_is_the_finger_force() -> None:
    from mmtele.ros2.source import TopicSource

    src = TopicSource(participant(DOMAIN), "/pad/wrench", field="wrench.force.z", scale=-2.0,
                      stale_after=0.05)
    assert math.isnan(src.sample())  # nothing yet: no sample, which the gate refuses
    pub = subprocess.Popen([sys.executable, "-c", _PUBLISHER.format(domain=DOMAIN)])
    try:
        assert pub.wait(timeout=60) == 0
    finally:
        if pub.poll() is None:
            pub.kill()
    deadline = time.time() + 5.0
    while src.taken + src.refused < 400 and time.time() < deadline:
        time.sleep(0.01)
    # every message taken (a reliable writer, a best-effort reader on loopback); the NaNs refused
    assert (src.taken, src.refused) == (396, 4)
    assert src.value == pytest.approx(-2.0 * 3.99) and src.stamp == 399.0
    assert src.sample(now=src.arrival + 0.01) == src.value
    assert math.isnan(src.sample(now=src.arrival + 0.06))  # stale: no sample
    with pytest.raises(Ros2Error, match="no field"):
        TopicSource(participant(DOMAIN), "/pad/wrench", field="wrench.force.w")
    with pytest.raises(Ros2Error, match="not a number"):
        TopicSource(participant(DOMAIN), "/pad/wrench", field="wrench.force")


def test_a_sides_record_goes_out_on_the_bags_topics() -> None:
    from cyclonedds.sub import DataReader
    from cyclonedds.topic import Topic

    from mmtele.record import COLUMNS
    from mmtele.ros2.domain import default_qos
    from mmtele.ros2.publisher import RecordPublisher, side_topics

    dp = participant(DOMAIN)
    topic = next(t for t in side_topics("robot") if t.name == "/force_sensor_ros/Force")
    reader = DataReader(dp, Topic(dp, dds_topic(topic.name), dds_type(topic.msgtype),
                                  qos=default_qos()), qos=default_qos())
    pub = RecordPublisher(participant(DOMAIN), "robot", tuple(COLUMNS), rate=100.0)
    assert pub.period == 10
    assert {t.name for t in side_topics("operator")} == \
        {t.name for t in TOPICS if t.name.startswith("/omega_x/")}
    row = np.full(len(COLUMNS), np.nan)
    row[list(COLUMNS).index("F1_meas")] = 4.5
    time.sleep(0.5)  # discovery
    for k in (0, 10, 20):
        pub.publish(k, row)
    deadline = time.time() + 5.0
    got: list = []
    while len(got) < 3 and time.time() < deadline:
        got += reader.take(N=10)
        time.sleep(0.01)
    assert [m.wrench.force.y for m in got] == [4.5] * 3  # the bag's field for F1_meas
    assert [m.header.stamp.nanosec for m in got] == [0, 10_000_000, 20_000_000]
    assert got[0].header.frame_id == "panda_leftfinger"


def test_the_scenario_says_which_backend_takes_a_topic() -> None:
    with pytest.raises(ScenarioError, match="needs a robot backend that runs outside"):
        load_scenario("live", ["sensors.finger_force.source=ros2"])
    with pytest.raises(ScenarioError, match="Franka Hand measures no finger force"):
        load_scenario("live", ["robot.backend=franka"])
    with pytest.raises(ScenarioError):
        load_scenario("franka-standin", ["ros2.domain_id=300"])
    sc = load_scenario("franka-standin")
    assert sc.robot.backend == "franka" and sc.sensors.finger_force.source == "ros2"
