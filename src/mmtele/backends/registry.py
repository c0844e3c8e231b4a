"""The one place that maps a backend's name to what it is: its class, its extra, its capabilities.

As ros2_control's hardware interface chooses a component by name from one plugin registry (and
its mock hardware is one more plugin), a scenario names its robot backend (``robot.backend``)
and its device backend (``operator_side.device.backend``), and everything mmtele does with a backend
asks this table: which extra it needs, whether the compiled loop runs it or a Python object does,
what the record's truth columns mean, which engine's version keys a sweep's figures. Nothing
outside this module and the scenario's schema compares a backend's name.

Each class is named as ``"module:attribute"`` and imported only when a side builds it (as
pluginlib names a plugin's class), so that reading this table loads no optional package and no
layer above the backends. A class there follows the lifecycle of
:class:`~mmtele.seam.RobotBackend` or :class:`~mmtele.seam.DeviceBackend`.

Adding a backend takes three files: its module, its row here, and its name in the scenario's
schema (``tests/test_registry.py`` checks that the two lists agree).
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass
from typing import Any, Literal

from mmtele.errors import ScenarioError

Truth = Literal["exact", "fitted", "none"]


@dataclass(frozen=True)
class _Kind:
    """What every backend's row says."""

    name: str
    says: str
    """One line, for ``--help`` and the docs."""
    extra: str | None = None
    """The optional packages it needs (``pip install 'mmtele[extra]'``), or None."""
    compiled: bool = False
    """True: its read and write are compiled functions that the fused loop and the live ticks
    call (mmtele's own plant, the simulated device). False: a Python object (``live``) between
    two compiled halves."""
    live: str | None = None
    """``module:function`` that builds the live backend object: a robot's from ``(sc, robot)``,
    ``robot`` being the scenario's simulated robot bundle (its sensor bank and tapes), a
    device's from ``(sc)``; None for a compiled one."""


@dataclass(frozen=True)
class RobotKind(_Kind):
    """A robot backend: what ``robot.backend: <name>`` means."""

    simulation: str | None = None
    """``module:Class(sc)`` that runs the scenario in ``mmtele run`` when the fused loop does not
    (an engine of its own); None: the fused loop, or (``simulated`` False) no simulation."""
    simulated: bool = True
    """``mmtele run`` can run it: the robot and the object are simulated."""
    truth: Truth = "none"
    """What the record's contact truth is: ``exact`` (the object is the estimators' model class,
    its parameters are the truth), ``fitted`` (a contact of another engine, judged against its
    own windowed batch fit), ``none`` (hardware: no truth)."""
    engine: str | None = None
    """The distribution whose version a sweep's run key carries (its figures change with it)."""
    stills: bool = False
    """A run writes stills of the scene into its folder (``frames_into``) and can be viewed
    (``--view``)."""
    before_import: str | None = None
    """``module:function()`` to call before the engine is imported (its rendering backend)."""
    reference: str | None = None
    """``module:function(sc, n)``: the last record row a live run of ``n`` ticks on this robot is
    judged against, where that is not a simulation of it (a recording's offline replay); None:
    the simulation (``simulated``), or no reference (hardware)."""
    played: str | None = None
    """The scenario key (dotted) naming the recording it plays, which a report names beside
    the backend; None: it plays none."""


@dataclass(frozen=True)
class DeviceKind(_Kind):
    """A device backend: what ``operator_side.device.backend: <name>`` means."""

    preflight: str | None = None
    """``module:function()`` that checks, before anything starts, what the extra alone does not
    (a vendor's own library), raising a one-line error."""


ROBOTS: dict[str, RobotKind] = {k.name: k for k in (
    RobotKind("sim", "mmtele's own plant: the contact is exactly the estimators' model class",
              compiled=True, truth="exact"),
    RobotKind("mujoco", "a Panda in MuJoCo holding a flexcomp object",
              extra="mujoco", live="mmtele.simulation.mujoco_run:live_robot",
              simulation="mmtele.simulation.mujoco_run:MujocoSimulation", truth="fitted",
              engine="mujoco", stills=True,
              before_import="mmtele.backends.mujoco_frames:choose_gl"),
    RobotKind("franka", "a Franka robot through libfranka (or its stand-in, franky-sim)",
              extra="franka", live="mmtele.backends.franka:live_robot", simulated=False),
    RobotKind("playback", "a recorded run's measurements, played back tick by tick "
              "(robot.playback.file)", live="mmtele.backends.playback:live_robot",
              simulated=False, reference="mmtele.replay.replayer:offline_last",
              played="robot.playback.file"),
)}

DEVICES: dict[str, DeviceKind] = {k.name: k for k in (
    DeviceKind("sim", "the simulated device with the scripted operator's hand", compiled=True),
    DeviceKind("omega", "a Force Dimension omega.7 through its SDK", extra="omega",
               live="mmtele.backends.omega:live_device",
               preflight="mmtele.backends.omega:load_dhd"),
)}

SIMULATED_ROBOT = "sim"
"""The compiled robot backend (a live side's warm-up compiles its ticks on it)."""
SIMULATED_DEVICE = "sim"


def robot_kind(sc: Any) -> RobotKind:
    """The robot backend of scenario ``sc``."""
    try:
        return ROBOTS[sc.robot.backend]
    except KeyError:
        raise ScenarioError(f"robot.backend {sc.robot.backend!r} is none of "
                            f"{', '.join(ROBOTS)}") from None


def device_kind(sc: Any) -> DeviceKind:
    """The device backend of scenario ``sc``."""
    try:
        return DEVICES[sc.operator_side.device.backend]
    except KeyError:
        raise ScenarioError(f"operator_side.device.backend {sc.operator_side.device.backend!r} "
                            f"is none of {', '.join(DEVICES)}") from None


def load(ref: str) -> Any:
    """The attribute that ``"module:attribute"`` names, imported now."""
    module, _, attr = ref.partition(":")
    return getattr(importlib.import_module(module), attr)


__all__ = ["DEVICES", "ROBOTS", "SIMULATED_DEVICE", "SIMULATED_ROBOT", "DeviceKind", "RobotKind",
           "device_kind", "load", "robot_kind"]
