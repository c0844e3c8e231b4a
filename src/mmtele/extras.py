"""Which optional parts (extras) each command needs, checked before the command starts.

A command whose extra is missing fails at once with :class:`~mmtele.errors.MissingExtraError`,
naming the extra and how to install it, never in an import error once the run has started.
``make run`` installs every extra here that is a plain pip package
(``.[live,bag,view,mujoco,omega,franka,franka-sim,ros2,sweep,pandas]``), so every command the
README lists works after it (the omega device also needs the SDK's own library, which comes with
the device); ``pip install mmtele`` alone does the main job (``mmtele run``)."""

from __future__ import annotations

import argparse
import importlib.util
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from mmtele.backends.registry import DEVICES, ROBOTS, device_kind, load, robot_kind
from mmtele.errors import MissingExtraError


@dataclass(frozen=True)
class Extra:
    """One extra: its name in ``pip install 'mmtele[NAME]'``, the module it provides and the
    distribution that provides it."""

    name: str
    module: str
    distribution: str


EXTRAS = {e.name: e for e in (
    Extra("live", "zenoh", "eclipse-zenoh"),
    Extra("bag", "rosbags", "rosbags"),
    Extra("view", "foxglove", "foxglove-sdk"),
    Extra("mujoco", "mujoco", "mujoco, gymnasium-robotics"),
    Extra("omega", "forcedimension_core", "forcedimension-core"),
    Extra("franka", "pylibfranka", "pylibfranka"),
    Extra("ros2", "cyclonedds", "cyclonedds, rosbags"),
    Extra("franka-sim", "franky_sim", "franky-sim"),
    Extra("sweep", "distributed", "dask[distributed]"),
    Extra("pandas", "pandas", "pandas"),
)}

LIVE_COMMANDS = frozenset({"robot", "operator", "relay", "teleop",
                           "slave", "master"})  # the CLI's aliases of the first two
"""The commands that speak the live link (Zenoh)."""


def installed(extra: str) -> bool:
    """Whether ``extra``'s module can be imported (without importing it)."""
    if extra == "mujoco" and importlib.util.find_spec("gymnasium_robotics") is None:
        return False  # the Panda's meshes come from it
    if extra == "ros2" and importlib.util.find_spec("rosbags") is None:
        return False  # ROS 2's message definitions come from it
    return importlib.util.find_spec(EXTRAS[extra].module) is not None


def require(extra: str, what: str) -> None:
    """Raise :class:`MissingExtraError` if ``extra`` is missing, saying that ``what`` needs it
    (for needs a scenario states, known once it has loaded)."""
    if not installed(extra):
        e = EXTRAS[extra]
        raise MissingExtraError(
            f"{what} needs the {extra} extra ({e.distribution}), which is not installed: "
            f"pip install 'mmtele[{extra}]' (make test installs it)")


def require_backend(sc: Any) -> None:
    """Raise :class:`MissingExtraError` if the scenario ``sc``'s robot backend needs an extra
    that is missing (before anything is built or started)."""
    robot, device = robot_kind(sc), device_kind(sc)
    if robot.extra is not None:
        require(robot.extra, f"scenario {sc.name} (robot.backend: {robot.name})")
    if sc.sensors.finger_force.source == "ros2":
        require("ros2", f"scenario {sc.name} (sensors.finger_force.source: ros2)")
    if sc.ros2.publish:
        require("ros2", f"scenario {sc.name} (ros2.publish)")
    if device.extra is not None:
        require(device.extra, f"scenario {sc.name} (operator_side.device.backend: {device.name})")
    if device.preflight is not None:
        load(device.preflight)()  # a vendor's own library too, named in one line if missing


def _is_bag(source: str) -> bool:
    p = Path(source)
    return p.suffix in (".mcap", ".db3") or (p.is_dir() and (p / "metadata.yaml").is_file())


def needed(args: argparse.Namespace) -> list[tuple[str, str]]:
    """``(extra, what needs it)`` for every extra the parsed command line ``args`` needs."""
    out = []
    command = getattr(args, "command", None)
    if command in LIVE_COMMANDS:
        out.append(("live", f"mmtele {command}"))
    if getattr(args, "bag", False):
        out.append(("bag", f"mmtele {command} --bag"))
    if command == "replay" and _is_bag(args.source):
        out.append(("bag", "replaying a ROS 2 bag"))
    if getattr(args, "foxglove", None) is not None:
        out.append(("view", "--foxglove"))
    if getattr(args, "view", False):
        out.append(("mujoco", "--view"))
    if command == "sweep":
        out.append(("sweep", "mmtele sweep"))
    if command == "study":
        out.append(("sweep", f"mmtele study {args.study}"))
    if command == "study" and getattr(args, "mujoco", False):
        out.append(("mujoco", "study --mujoco"))
    sets = [str(a).replace(" ", "") for a in getattr(args, "set", None) or []]
    for key, option, kinds in (("operator_side.device.backend", "device", DEVICES),
                               ("robot.backend", "backend", ROBOTS)):
        for kind in kinds.values():
            if kind.extra is not None and (f"{key}={kind.name}" in sets
                                           or getattr(args, option, None) == kind.name):
                out.append((kind.extra, f"{key}={kind.name}"))
    if "ros2.publish=true" in sets or getattr(args, "ros2", False):
        out.append(("ros2", "--ros2"))
    return out


def check(args: argparse.Namespace) -> None:
    """Raise :class:`MissingExtraError` for the first extra ``args`` needs that is missing."""
    for extra, what in needed(args):
        if not installed(extra):
            e = EXTRAS[extra]
            raise MissingExtraError(
                f"{what} needs the {extra} extra ({e.distribution}), which is not installed: "
                f"pip install 'mmtele[{extra}]' (make run installs it)")
