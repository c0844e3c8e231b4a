"""mmtele: model-mediated teleoperation of a flexible object held in a robot's gripper.

The package reads like the block diagram of the system (DESIGN.md section 2):

- :mod:`mmtele.models`: the physics of the grasped object (Hunt-Crossley, Kelvin-Voigt, inertial).
- :mod:`mmtele.sim`: the robot side's environment: end effector, gripper, object, sensors.
- :mod:`mmtele.signals`: streaming low-pass filters and differentiators.
- :mod:`mmtele.estimation`: recursive least squares and the sub-model estimators.
- :mod:`mmtele.channel`: the delayed network between the two sides.
- :mod:`mmtele.master`: the operator side: scripted operator and local models.
- :mod:`mmtele.simulation`: the one place where the blocks are wired into a run.
- :mod:`mmtele.analysis`: metrics, spectra and reports.
"""

from mmtele.errors import (
    LogFileError,
    MmteleError,
    PacketError,
    SampleError,
    ScenarioError,
)

__version__ = "0.1.0"

__all__ = [
    "LogFileError",
    "MmteleError",
    "PacketError",
    "SampleError",
    "ScenarioError",
    "__version__",
]
