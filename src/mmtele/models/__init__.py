"""Physical models of the grasped object: contact (flexible) and inertial sub-models."""

from mmtele.models.hunt_crossley import (
    hc_force,
    hc_jacobian,
    hc_potential,
    kv_force,
    kv_jacobian,
    kv_potential,
)
from mmtele.models.inertial import inertial_force, inertial_jacobian

__all__ = [
    "hc_force",
    "hc_jacobian",
    "hc_potential",
    "inertial_force",
    "inertial_jacobian",
    "kv_force",
    "kv_jacobian",
    "kv_potential",
]
