# The thesis experiment with the operator squeezing and releasing through the gripper DoF.
# Squeezing moves the penetration over 1.5-4.5 mm, so ln x varies and ln K, n and B/K can be
# told apart: this is what makes the flexible parameters identifiable (docs/design.md, "The thesis experiment").
base: paper
name: paper-squeeze
description: >
  As paper, with the grip squeezed and released around 3 mm penetration (width +-3 mm at 0.25 Hz)
  from 5 s to 145 s, through both bands.
operator:
  grip:
    - {start: 5 s, duration: 140 s, frequency: 0.25 Hz, amplitude: 3 mm, ramp: 2 s}
