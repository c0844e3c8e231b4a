# The live robot side on a Franka robot through libfranka, against the stand-in
# (python -m mmtele.tools.franka_standin: franky-sim with a 300 g, 50 mm block and a pad
# sensor on ROS 2). The operator holds the block at 40 mm, squeezes it slowly by 2 mm, and
# carries it in 3 cm circles at 0.25 Hz from 10 s on (the operator's clock: against franky-sim,
# which may run slower than real time, the grasp and the lift need that long of it; the arm
# sees the circles faster by as much, from about 1.4 times on a quiet 2-core machine with
# MuJoCo 4.1 to 10 times on a loaded one. 0.25 Hz gives the mass 0.07 m/s^2 or more to be
# weighed by, and keeps the circles inside the reference limiter's 0.5 m/s and 10 m/s^2 at 10x).
base: live
name: franka-standin
description: >
  The live robot side on a Franka robot (franky-sim on loopback, real time ignored), the finger
  force from the stand-in's pad sensor on ROS 2, a 300 g block grasped at 40 mm.
duration: 220 s
object:
  mass: 300 g
  width: 50 mm
robot:
  backend: franka
  franka: {ip: 127.0.0.1, realtime: ignore}
sensors:
  finger_force: {source: ros2, topic: /force_sensor_ros/Force, field: wrench.force.z}
operator:
  hold_width: 40 mm
  motion:
    - {start: 10 s, duration: 200 s, frequency: 0.25 Hz, amplitude: [30 mm, 30 mm], phase: [0.0, 1.5708], ramp: 2 s}
  grip:
    - {start: 10 s, duration: 200 s, frequency: 0.1 Hz, amplitude: 2 mm, ramp: 2 s}
