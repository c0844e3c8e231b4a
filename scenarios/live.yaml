# The default of the live runtime (mmtele operator / robot / teleop): the teleop scenario with a
# hand on the device, the network left to the real link (and the relay, when one runs), and a
# fade that takes the force to zero within 100 ms of link loss (80 ms).
base: teleop
name: live
description: >
  As teleop, for two processes over a real link: no simulated delay, an 80 ms fade on link loss.
channel:
  forward: {delay: 0 ms}
  backward: {delay: 0 ms}
operator_side:
  fade_time: 80 ms
  link_timeout: 150 ms
