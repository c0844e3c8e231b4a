# Hold and release on a block that relaxes: the relaxation is the main signal. The paper block
# (its mass, width and Hunt-Crossley contact) with one Maxwell branch in parallel
# (models/relaxing.py). The grip is held at 3 mm penetration per finger; twice, it squeezes 1.5 mm
# more per finger over 0.3 s, holds for 20 s (ten of the branch's time constants) and releases.
# No motion: the flexible model is what this case is about.
name: relax-hold
description: >
  The paper block with a Maxwell branch of 3000 N/m relaxing over 2 s, held at 3 mm and squeezed
  by 1.5 mm more per finger twice (10-30 s and 40-60 s), each squeeze held 20 s, then released.
seed: 1
duration: 70 s
object:
  contact:
    relax:
      - {k: 3000 N/m, tau: 2 s}
operator:
  hold_width: 54 mm
  grip:
    - {start: 10 s, duration: 20 s, shape: hold, amplitude: 3 mm, ramp: 0.3 s}
    - {start: 40 s, duration: 20 s, shape: hold, amplitude: 3 mm, ramp: 0.3 s}
estimation:
  # the three contact classes side by side, the one sent chosen by how well each predicts the
  # next second of force; a memory of 20 s (three of the longest time constants users meet),
  # for every class alike
  flexible: {method: select, forgetting: 0.99995}
  inertial: {method: mass_bias}
operator_side:
  # the squeezed force (up to 28 N on the robot's finger) within the device's 8 N: the operator
  # feels the relaxation, not the device's limit
  grip_force_scale: 4.0
safety:
  # a script squeezes on schedule and feels nothing: a fade changes nothing it does
  grip_on_fade: follow
analysis:
  # the first squeeze (in which the class in use changes), the release, and the second
  # squeeze, after the choice has settled
  flexible_windows: {squeezed: [12 s, 30 s], released: [32 s, 40 s], squeezed_again: [42 s, 60 s]}
  flexible_views: {squeezed: [9 s, 35 s]}
