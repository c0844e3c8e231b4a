"""Backends: what the two sides talk to across the seam (:mod:`mmtele.backends.seam`).

- :mod:`mmtele.backends.sim_robot`: the simulated robot, the plant (:mod:`~mmtele.backends.plant`)
  and its sensors (:mod:`~mmtele.backends.sensors`);
- :mod:`mmtele.backends.device`: the simulated device, a scripted operator
  (:mod:`~mmtele.backends.script`) as a position source or as a hand.
"""
