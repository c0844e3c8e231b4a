# The closed loop the delay study (mmtele study delay) runs every architecture on: the thesis's
# block, squeezed and carried in circles by a hand on the device, with the robust estimators.
base: paper-squeeze
name: teleop
description: >
  The 305 g block squeezed (width +-3 mm at 0.25 Hz) and carried in 5 cm circles at 0.5 Hz by an
  operator's hand on the device, which feels the rendered forces (operator_side.operator: hand), over a
  link of 100 ms round trip; estimators gauss_newton / mass_bias.
duration: 40 s
operator:
  motion:
    - {start: 2 s, duration: 36 s, frequency: 0.5 Hz, amplitude: [50 mm, 50 mm], phase: [0.0, 1.5708]}
  grip:
    - {start: 2 s, duration: 36 s, frequency: 0.25 Hz, amplitude: 3 mm, ramp: 2 s}
operator_side:
  operator: hand
safety:
  grip_on_fade: hold  # a hand closes when the force it pushed against fades
estimation:
  flexible: {method: gauss_newton}
  inertial: {method: mass_bias, m0: 500 g}  # the default prior, not the thesis's exact guess
  beside: null                              # these are already mmtele's estimators
channel:
  forward: {delay: 50 ms}
  backward: {delay: 50 ms}
analysis:
  inertial_windows: {}
  flexible_windows: {}
