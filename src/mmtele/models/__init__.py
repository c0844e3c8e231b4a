"""Physical models of the grasped object: contact (flexible) and inertial sub-models."""

from mmtele.models.contact import (
    CONTACT_HUNT_CROSSLEY,
    CONTACT_KELVIN_VOIGT,
    CONTACT_MODELS,
    CONTACT_RELAXING,
    contact_force,
    contact_forces,
    contact_jacobians,
    contact_model_of,
    contact_potential,
    hc_force,
    hc_potential,
    kv_force,
    kv_potential,
)
from mmtele.models.inertial import GRAVITY_W, inertial_force, inertial_jacobian

__all__ = [
    "CONTACT_HUNT_CROSSLEY",
    "CONTACT_KELVIN_VOIGT",
    "CONTACT_RELAXING",
    "CONTACT_MODELS",
    "GRAVITY_W",
    "contact_force",
    "contact_forces",
    "contact_model_of",
    "contact_jacobians",
    "contact_potential",
    "hc_force",
    "hc_potential",
    "inertial_force",
    "inertial_jacobian",
    "kv_force",
    "kv_potential",
]
