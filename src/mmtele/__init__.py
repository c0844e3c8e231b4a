"""mmtele: model-mediated teleoperation of a flexible object held in a robot's gripper.

The package's tree is the system's block diagram (``docs/architecture.md``):

- :mod:`mmtele.models`: the physics of the grasped object (contact models, inertial model).
- :mod:`mmtele.robot`: the robot side: controller, input gate, filters, estimators, its step.
- :mod:`mmtele.operator`: the operator side: rendering, the proxy coupling, safety, its step.
- :mod:`mmtele.channel`: between them: packets, the network, the receiver's rule, the send policy.
- :mod:`mmtele.backends`: what the sides talk to across the seam: the simulated robot and device.
- :mod:`mmtele.baselines`: the classic bilateral architectures, for comparison.
- :mod:`mmtele.signals`, :mod:`mmtele.estimation`: streaming filters and estimators.
- :mod:`mmtele.simulation`: the builder and the loop, wired as a table.
- :mod:`mmtele.runtime`, :mod:`mmtele.bag`, :mod:`mmtele.analysis`, :mod:`mmtele.studies`: live
  processes, recordings, metrics and reports, studies.
"""

from mmtele.compiled_cache import use_source_keyed_cache

use_source_keyed_cache()  # before numba is imported: compiled code per version of the source

from mmtele.heap import prefer_system_arrow_pool  # noqa: E402

prefer_system_arrow_pool()  # before pyarrow is imported

from mmtele.errors import (  # noqa: E402
    LogFileError,
    MmteleError,
    PacketError,
    ScenarioError,
)

__version__ = "0.1.0"

__all__ = [
    "LogFileError",
    "MmteleError",
    "PacketError",
    "ScenarioError",
    "__version__",
]
