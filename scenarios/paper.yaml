# The thesis experiment (docs/design.md, "The thesis experiment"), grip held. Calibration: docs/calibration.md.
name: paper
description: >
  The 305 g silicone block, already grasped, is carried in circles in the horizontal plane:
  a fast band (0.5 Hz, 20-45 s), then a slow band (0.12 Hz, 60-140 s), with rests between.
  The grip is held at 3 mm penetration per finger.
seed: 1
duration: 150 s
operator:
  hold_width: 54 mm
  motion:
    - {start: 20 s, duration: 25 s, frequency: 0.5 Hz, amplitude: [75 mm, 75 mm], phase: [0.0, 1.5708]}
    - {start: 60 s, duration: 80 s, frequency: 0.12 Hz, amplitude: [75 mm, 75 mm], phase: [0.0, 1.5708]}
estimation:
  # mmtele's robust pair in front: the operator side renders from them, from mmtele's default
  # mass prior (0.5 kg)
  flexible: {method: gauss_newton}
  inertial: {method: mass_bias}
  # the thesis's estimators on the same samples, for the reproduction of its figures (recorded,
  # not sent), with the thesis's initial guess; its mass guess, 305 g, is its block's true mass
  beside:
    flexible: {method: thesis}
    inertial: {method: thesis, m0: 305 g}
safety:
  # the thesis's operator is a script that squeezes on schedule and feels nothing: a fade changes
  # nothing it does, so the grip follows it as in the thesis (the default, hold, is for a hand)
  grip_on_fade: follow
analysis:
  # the thesis's windows: inertial fast from its magnified plot (30-45 s), slow 60-140 s;
  # flexible fast 20-45 s, slow 60-100 s (its section 4.2)
  inertial_windows: {fast: [30 s, 45 s], slow: [60 s, 140 s]}
  flexible_windows: {fast: [20 s, 45 s], slow: [60 s, 100 s]}
  # the figures' magnified views: the thesis's own
  inertial_views: {fast: [30 s, 45 s], slow: [80 s, 100 s]}
  flexible_views: {fast: [35 s, 45 s], slow: [85 s, 110 s]}
