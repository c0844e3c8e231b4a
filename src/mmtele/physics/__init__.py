"""The simulator's physics: the gripper and its object (:mod:`~mmtele.physics.plant`), the
sensors' noise and bias (:mod:`~mmtele.physics.sensors`) and the operator's script
(:mod:`~mmtele.physics.script`). The simulated backends in :mod:`mmtele.backends` run them
behind the seam; nothing here knows a backend."""
