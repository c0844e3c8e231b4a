# The thesis experiment with the squeeze, on a block that relaxes: a Hunt-Crossley elastic branch
# (the paper block's) with one Maxwell branch in parallel (models/relaxing.py). Squeezed at
# 0.25 Hz, the branch's 2 s time constant makes the force lead the penetration and lag behind it
# on release, a hysteresis no Hunt-Crossley contact can produce.
base: paper-squeeze
name: paper-relax
description: >
  As paper-squeeze, on a block that relaxes: a Maxwell branch of 3000 N/m relaxing over 2 s in
  parallel with the paper block's Hunt-Crossley contact.
object:
  contact:
    relax:
      - {k: 3000 N/m, tau: 2 s}
estimation:
  # the three contact classes side by side, the one sent chosen by how well each predicts the
  # next second of force; a memory of 20 s for every class alike
  flexible: {method: select, forgetting: 0.99995}
