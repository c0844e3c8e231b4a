"""Backends: what the two sides talk to across the seam (:mod:`mmtele.seam`).

- :mod:`mmtele.backends.sim_robot`: the simulated robot, the plant (:mod:`~mmtele.physics.plant`)
  and its sensors (:mod:`~mmtele.physics.sensors`);
- :mod:`mmtele.backends.sim_device`: the simulated device, a scripted operator
  (:mod:`~mmtele.physics.script`) as a position source or as a hand.
"""
