# The thesis's control experiment: paper.yaml with a rigid object. A very stiff contact and no
# shift between the fingers, so the object moves exactly with the gripper. The thesis ran it to
# show that the inertial estimator's low-frequency failure was not caused by flexibility.
base: paper
name: paper-rigid
description: >
  As paper, with a rigid object: contact stiffness 100 times the silicone's, no shift.
object:
  shift: false
  contact: {K: 8.0e6, B: 2.4e5, n: 1.5}
operator:
  hold_width: 59.7 mm        # 0.15 mm penetration: about 15 N, near the silicone grip
