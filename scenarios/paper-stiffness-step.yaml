# paper-squeeze with the object's stiffness stepping up by half at 75 s (a second, stiffer
# object, or the same one stiffening): how fast does an estimator re-converge?
base: paper-squeeze
name: paper-stiffness-step
description: >
  As paper-squeeze, with the contact stiffness stepping from 8.0e4 to 1.2e5 N/m^1.5 at 75 s.
object:
  changes:
    - {at: 75 s, K: 1.2e5}
