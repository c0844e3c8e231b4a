"""The robot side's environment: end effector, gripper, grasped object and sensors."""

from mmtele.sim.plant import (
    CONTACT_HUNT_CROSSLEY,
    CONTACT_KELVIN_VOIGT,
    PlantParams,
    Truth,
    X,
    plant_energy,
    plant_init,
    plant_step,
)
from mmtele.sim.sensors import SensorBank, sensor_bank_step

__all__ = [
    "CONTACT_HUNT_CROSSLEY",
    "CONTACT_KELVIN_VOIGT",
    "PlantParams",
    "SensorBank",
    "Truth",
    "X",
    "plant_energy",
    "plant_init",
    "plant_step",
    "sensor_bank_step",
]
