"""A stand-in for a Franka rig: franky-sim with a block between the fingers and a pad sensor on
ROS 2 (the franka-sim extra). ``python -m mmtele.tools.franka_standin``.

franky-sim (PyPI, Apache-2.0) serves the libfranka network protocol on loopback with MuJoCo
inside, so ``mmtele robot --backend franka --robot-ip 127.0.0.1`` runs against it as against an
arm. This adds what a rig has and franky-sim lacks:

- **the object**: a block (``--mass``, ``--width`` along the fingers' axis) on a pedestal
  between the open fingers, its contacts soft (``--stiffness`` [N/m], MuJoCo's direct
  ``solref``); once the fingers have held it for 0.3 s (the pad's force above 1 N), the
  pedestal sinks 10 cm, as an assistant takes a support away, and the block hangs in the grasp;
- **the wrist force**: franky-sim reports ``O_F_ext_hat_K`` as zero; here it is the force the
  block's contacts exert on the fingers, in the base frame, which is what libfranka's estimate
  of the external wrench would see of a held object;
- **the pad sensor**: the left finger's normal force on the block, published each step as a
  ``geometry_msgs/msg/WrenchStamped`` (``force.z``, frame ``panda_leftfinger``, stamped with
  the simulation's time) on ``--topic``, as a fingertip force/torque sensor's ROS 2 driver does
  (loopback only, :mod:`mmtele.ros2.domain`).

franky-sim steps MuJoCo in Python, slower than real time (about 0.4x on a 2-core machine); its
clock is the simulation's, which the robot's state carries.
"""

from __future__ import annotations

import argparse
import dataclasses
import signal
import sys
import xml.etree.ElementTree as ET
from typing import Any

import numpy as np

EE_START = (0.554, 0.0, 0.521)  # franky-sim's end effector at its initial joints [m]


def _build(args: argparse.Namespace) -> tuple[Any, Any]:
    from franky_sim.mujoco_simulator import FrankaMujocoRobot, MujocoSimulator

    sim = MujocoSimulator()
    robot = sim.add_robot(initial_hand_width=0.08)
    option = sim.scene.find("option")
    if option is None:
        option = ET.SubElement(sim.scene, "option")
    option.set("cone", "elliptic")  # a grasp that holds without creeping down the pads
    option.set("impratio", "10")
    x, y, z = EE_START
    h = 0.02  # the block's half height and half depth [m]
    block = ET.SubElement(sim.worldbody, "body", name="block", pos=f"{x} {y} {z - 0.005}")
    ET.SubElement(block, "freejoint", name="block_joint")
    ET.SubElement(block, "geom", name="block", type="box", mass=f"{args.mass}",
                  size=f"{h} {args.width / 2} {h}", friction="2.0 0.02 0.002",
                  solref=f"-{args.stiffness} -{args.damping}", condim="4",
                  rgba="0.85 0.45 0.2 1")
    top = z - 0.005 - h
    pedestal = ET.SubElement(sim.worldbody, "body", name="pedestal", mocap="true",
                             pos=f"{x} {y} {top / 2}")
    ET.SubElement(pedestal, "geom", name="pedestal", type="box",
                  size=f"0.015 0.012 {top / 2}", rgba="0.5 0.5 0.55 1")

    class SensingRobot(FrankaMujocoRobot):  # franky-sim's robot, with a wrist force
        wrench = np.zeros(6)

        @property
        def state(self) -> Any:
            return dataclasses.replace(super().state,
                                       O_F_ext_hat_K=tuple(float(v) for v in self.wrench))

    robot.__class__ = SensingRobot
    return sim, robot


class _Sensors:
    """After each step: the block's contact forces on the fingers (the wrist force) and the
    left finger's normal force (the pad sensor), published."""

    def __init__(self, sim: Any, robot: Any, writer: Any, msg: Any) -> None:
        import mujoco

        self.mj, self.sim, self.robot, self.writer, self.msg = mujoco, sim, robot, writer, msg
        m = sim.model
        self.block = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "block")
        fingers = {mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, f"robot0_{n}_finger")
                   for n in ("left", "right")}
        self.left = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "robot0_left_finger")
        self.on_robot = {g for g in range(m.ngeom) if m.geom_bodyid[g] in fingers}
        self.f6 = np.zeros(6)
        self.t = 0.0
        self.held = 0  # steps the pad has pressed
        self.lowered = 0.0  # how far the pedestal has sunk [m]

    def __call__(self, _sim: Any) -> None:
        mj, m, d = self.mj, self.sim.model, self.sim.data
        total = np.zeros(3)
        pad = 0.0
        for i in range(d.ncon):
            c = d.contact[i]
            if self.block not in (c.geom1, c.geom2):
                continue
            other = c.geom2 if c.geom1 == self.block else c.geom1
            if other not in self.on_robot:
                continue
            mj.mj_contactForce(m, d, i, self.f6)
            frame = c.frame.reshape(3, 3)
            f_world = frame.T @ self.f6[:3]  # on geom2, from geom1, in the world frame
            on_finger = f_world if other == c.geom2 else -f_world
            total += on_finger
            if m.geom_bodyid[other] == self.left:
                pad += abs(self.f6[0])  # the contact's normal force
        self.robot.wrench[:3] = total
        self.held = self.held + 1 if pad > 1.0 else 0
        if (self.held > 300 or self.lowered > 0.0) and self.lowered < 0.1:
            self.lowered += 2e-4  # 0.2 m/s
            d.mocap_pos[0, 2] -= 2e-4
        self.t += 1e-3
        msg = self.msg
        sec = int(self.t)
        msg.header.stamp.sec, msg.header.stamp.nanosec = sec, int(round((self.t - sec) * 1e9))
        msg.wrench.force.z = pad
        self.writer.write(msg)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m mmtele.tools.franka_standin",
                                 description=__doc__.split("\n\n")[0])
    ap.add_argument("--mass", type=float, default=0.3, help="the block's mass [kg]")
    ap.add_argument("--width", type=float, default=0.05, help="its width between the "
                    "fingers [m]")
    ap.add_argument("--stiffness", type=float, default=10000.0, help="its contacts' [N/m]")
    ap.add_argument("--damping", type=float, default=100.0, help="its contacts' [N s/m]")
    ap.add_argument("--topic", default="/force_sensor_ros/Force")
    ap.add_argument("--domain", type=int, default=0, help="the ROS 2 domain")
    ap.add_argument("--hostname", default="127.0.0.1", help="a loopback address to serve on")
    args = ap.parse_args(argv)
    if not args.hostname.startswith("127."):
        print("mmtele franka stand-in: it serves on loopback only (127.0.0.0/8)",
              file=sys.stderr)
        return 2
    try:
        import franky_sim
    except ImportError:
        print("mmtele franka stand-in: needs franky-sim: pip install 'mmtele[franka-sim]'",
              file=sys.stderr)
        return 2
    from cyclonedds.pub import DataWriter
    from cyclonedds.topic import Topic

    from mmtele.ros2.domain import dds_topic, default_qos, participant
    from mmtele.ros2.types import dds_type, default

    dp = participant(args.domain)
    qos = default_qos()
    msgtype = "geometry_msgs/msg/WrenchStamped"
    writer: Any = DataWriter(dp, Topic(dp, dds_topic(args.topic), dds_type(msgtype), qos=qos),
                             qos=qos)
    msg = default(msgtype)
    msg.header.frame_id = "panda_leftfinger"
    sim, robot = _build(args)
    signal.signal(signal.SIGTERM, lambda *_: (_ for _ in ()).throw(KeyboardInterrupt))
    with sim, franky_sim.SimulationServer(sim, hostname_candidates=[args.hostname]) as server:
        sim.register_post_step_callback(_Sensors(sim, robot, writer, msg))
        print(f"franka stand-in: robot at {args.hostname}, pad sensor on {args.topic} "
              f"(ROS 2 domain {args.domain})", flush=True)
        try:
            server.run_forever()
        except KeyboardInterrupt:
            pass
    return 0


if __name__ == "__main__":
    sys.exit(main())
