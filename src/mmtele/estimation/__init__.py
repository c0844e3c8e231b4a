"""Online estimation of the object's sub-models from the robot side's filtered signals."""

from mmtele.estimation.flexible import thesis_flexible_step
from mmtele.estimation.inertial import thesis_inertial_step
from mmtele.estimation.rls import RecursiveLeastSquares, rls_scalar_update, rls_update

__all__ = [
    "RecursiveLeastSquares",
    "rls_scalar_update",
    "rls_update",
    "thesis_flexible_step",
    "thesis_inertial_step",
]
