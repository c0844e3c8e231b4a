# The estimator study (mmtele study estimators) as a sweep spec: every part's runs go to Dask
# together. `mmtele sweep` runs it too (its table then holds the task's figures); the study
# reads the records and writes its own report.
name: study-estimators
description: >-
  Every estimator on every case, against the truth and the Cramer-Rao bound; the spread of the
  final estimates over seeds; our RLS against padasip and statsmodels. Every method starts from
  the thesis's guess, K = 50, B = 5, n = 1.3, and m = 0.5 kg (the thesis's own mass guess was
  the true mass, which would make convergence trivial).
seeds: [1]
parts:
  # the longest run first (padasip and statsmodels in Python loops, about 30 s), so that it does
  # not run alone at the end
  - name: references
    task: estimators.references
    base: paper-squeeze
  - name: cases
    task: estimators.case
    set: {estimation.inertial.m0: 0.5 kg}
    cases:
      grip held: {base: paper}
      grip squeezed: {base: paper-squeeze}
      noise x0.5:
        base: paper-squeeze
        set:
          sensors.finger_force.noise: 0.005
          sensors.wrist_wrench.noise: [0.015, 0.015, 0.015]
          sensors.ee_twist.noise: [2.5e-4, 2.5e-4, 2.5e-4]
      noise x2:
        base: paper-squeeze
        set:
          sensors.finger_force.noise: 0.02
          sensors.wrist_wrench.noise: [0.06, 0.06, 0.06]
          sensors.ee_twist.noise: [1.0e-3, 1.0e-3, 1.0e-3]
      noise x4:
        base: paper-squeeze
        set:
          sensors.finger_force.noise: 0.04
          sensors.wrist_wrench.noise: [0.12, 0.12, 0.12]
          sensors.ee_twist.noise: [2.0e-3, 2.0e-3, 2.0e-3]
      wrist bias:
        base: paper-squeeze
        set: {sensors.wrist_wrench.bias: [0.02, -0.02, 0.05]}
      stiffness step: {base: paper-stiffness-step}
      heavy object: {base: paper-heavy}
    zip:
      # flexible / inertial: the thesis's pair, then the recommended ones
      - estimation.flexible.method: [thesis, gauss_newton, double_stage, kelvin_voigt]
        estimation.inertial.method: [thesis, mass_bias, mass_bias, mass_bias]
  - name: efficiency
    # without forgetting every estimator uses all the data, as the bound does
    task: estimators.efficiency
    base: paper-squeeze
    set:
      estimation.inertial.m0: 0.5 kg
      estimation.flexible.forgetting: 1.0
      estimation.inertial.forgetting: 1.0
    zip:
      - estimation.flexible.method: [thesis, gauss_newton]
        estimation.inertial.method: [thesis, mass_bias]
    seeds: [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16]
  - name: mujoco
    # a Panda holding a flexcomp block (the mujoco extra; only with --mujoco): the grip squeezed
    # and released from 1 s to 16 s, then held; 50 mm circles from 18 s to 26 s; at rest after
    task: estimators.mujoco
    base: paper-squeeze
    set:
      duration: 30 s
      robot.backend: mujoco
      estimation.beside: null
      operator.grip: [{start: 1 s, duration: 15 s, frequency: 0.25 Hz, amplitude: 3 mm,
                       ramp: 1 s}]
      operator.motion: [{start: 18 s, duration: 8 s, frequency: 0.5 Hz,
                         amplitude: [50 mm, 50 mm], phase: [0.0, 1.5708]}]
      analysis.inertial_windows: {moving: [18 s, 26 s], rest: [26 s, 30 s]}
      analysis.flexible_windows: {squeezed: [5 s, 16 s], held: [20 s, 30 s]}
      analysis.inertial_views: {}
      analysis.flexible_views: {}
      object.mujoco.count: 3
      # the declared noise left at the sensor's: the estimators take the residual's from the data
      estimation.flexible: {method: gauss_newton}
      estimation.inertial: {method: mass_bias, m0: 0.5 kg}
    cases:
      soft: {}
      soft, noise x4:
        set:
          sensors.finger_force.noise: 0.04
          sensors.wrist_wrench.noise: [0.12, 0.12, 0.12]
          sensors.ee_twist.noise: [2.0e-3, 2.0e-3, 2.0e-3]
      stiffer (400 kPa): {set: {object.mujoco.young: 4e5}}
      stiffer, noise x4:
        set:
          object.mujoco.young: 4e5
          sensors.finger_force.noise: 0.04
          sensors.wrist_wrench.noise: [0.12, 0.12, 0.12]
          sensors.ee_twist.noise: [2.0e-3, 2.0e-3, 2.0e-3]
      heavier (1 kg): {set: {object.mass: 1 kg}}
      heavier, noise x4:
        set:
          object.mass: 1 kg
          sensors.finger_force.noise: 0.04
          sensors.wrist_wrench.noise: [0.12, 0.12, 0.12]
          sensors.ee_twist.noise: [2.0e-3, 2.0e-3, 2.0e-3]
      soft, width online:
        set: {estimation.flexible.refine_width: true, estimation.flexible.width: 61 mm}
      # the grip held all run, the width estimated from the block's own: it must stay there
      soft, held, width online:
        set: {operator.grip: [], estimation.flexible.refine_width: true}
      stiffer, double_stage:
        set: {object.mujoco.young: 4e5, estimation.flexible.method: double_stage}
      # a Franka's external force estimate is about this noisy per axis
      soft, wrist noise 0.1 N: {set: {sensors.wrist_wrench.noise: [0.1, 0.1, 0.1]}}
      soft, wrist noise 0.5 N: {set: {sensors.wrist_wrench.noise: [0.5, 0.5, 0.5]}}
