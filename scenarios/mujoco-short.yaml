# A 12 s MuJoCo case (every other key at its default, the paper block's): the coarse object
# (2x2x2 vertices), squeezed from 1 s, carried in circles from 6 s, with mmtele's estimators.
# The default suite runs it; mmtele run mujoco-short --view shows it.
name: mujoco-short
description: >
  12 s on the MuJoCo Panda: the coarse flexcomp block squeezed from 1 s, carried in circles
  from 6 s (needs the mujoco extra).
duration: 12 s
robot: {backend: mujoco}
object:
  mujoco: {count: 2}
operator:
  motion:
    - {start: 6 s, duration: 6 s, frequency: 0.5 Hz, amplitude: [50 mm, 50 mm], phase: [0.0, 1.5708]}
  grip:
    - {start: 1 s, duration: 11 s, frequency: 0.25 Hz, amplitude: 3 mm, ramp: 1 s}
estimation:
  # the declared noise left at the sensor's, n_range at its default: the flexcomp departs from
  # Hunt-Crossley by some 0.3 N RMS, and the estimator takes that residual from the data
  flexible: {method: gauss_newton}
  inertial: {method: mass_bias, m0: 500 g}
  beside: null
analysis:
  inertial_windows: {moving: [7 s, 12 s]}
  flexible_windows: {squeezed: [4 s, 12 s]}
