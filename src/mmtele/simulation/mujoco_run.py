"""A scenario run on the MuJoCo backend (``robot.backend: mujoco``).

The robot side, the channel and the operator side are the simulation's own blocks
(:class:`~mmtele.simulation.builder.Simulation`); the robot is :class:`~mmtele.backends.
mujoco_robot.MujocoRobot`, run by the general path (:mod:`mmtele.simulation.general`), which
calls each side's compiled step from Python once per tick. Before the clock starts the robot
grasps the object from its support and lifts it to the scenario's start position, closing to the
operator's first grip width with the gripper's force limit.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

from numpy.typing import NDArray

from mmtele.scenario import Scenario


def object_spec(sc: Scenario) -> Any:
    """The scene's object from the scenario's ``object`` keys."""
    from mmtele.backends.mujoco_scene import ObjectSpec

    o, mj = sc.object, sc.object.mujoco
    return ObjectSpec(width=o.width, depth=mj.depth, height=mj.height, mass=o.mass,
                      young=mj.young, poisson=mj.poisson, damping=mj.damping, count=mj.count,
                      friction=mj.friction)


class MujocoSimulation:
    """A scenario's blocks with the MuJoCo robot; :meth:`run` as
    :meth:`mmtele.simulation.builder.Simulation.run` is called."""

    def __init__(self, sc: Scenario, keep: bool = False) -> None:
        from mmtele.backends.mujoco_robot import MujocoRobot
        from mmtele.simulation import build
        from mmtele.simulation.general import GeneralRun

        self.scenario = sc
        self.sim = build(sc, keep=keep)
        home = tuple(float(v) for v in sc.robot.start_position)
        self.robot = MujocoRobot(object_spec(sc), self.sim.robot.sensors, sc.dt,
                                 home=home)  # type: ignore[arg-type]
        self.robot.prepare(sc.operator.hold_width, sc.robot.gripper.force_max)
        self.general = GeneralRun(self.sim, robot=self.robot)

    @property
    def k(self) -> int:
        return self.general.k

    def counters(self) -> dict[str, Any]:
        out = self.sim.counters()
        out["backend"] = "mujoco"
        out["object_mass_kg"] = self.robot.object_mass()
        return out

    def run(self, chunk_ticks: int = 4096, progress: Callable[[int], None] | None = None,
            sink: Callable[[NDArray[Any]], None] | None = None,
            frames_into: Path | None = None) -> Any:
        """Run to the end (streamed to ``sink`` without ``keep``); with ``frames_into``, the
        stills of :mod:`mmtele.backends.mujoco_frames` are written there."""
        from mmtele.simulation.builder import RunResult

        strip = None
        if frames_into is not None:
            from mmtele.backends.mujoco_frames import FrameStrip, phase_ticks

            strip = FrameStrip(self.robot.m, phase_ticks(self.scenario))
            self.general.after_tick = lambda k: strip.maybe(k, self.robot.d)
        if self.sim.keep:
            wall = _timed(self.general.run)
        else:
            wall = self.general.run_streaming(progress, sink)
        counters = self.counters()
        if strip is not None and frames_into is not None:
            name = strip.write(frames_into)
            counters["frames"] = name if name else f"not rendered: {strip.reason}"
        return RunResult(self.scenario, self.sim.record if self.sim.keep else
                         self.sim.record[:0], counters=counters, wall_s=wall)


def _timed(f: Callable[[], Any]) -> float:
    import time

    t0 = time.perf_counter()
    f()
    return time.perf_counter() - t0


__all__ = ["MujocoSimulation", "object_spec"]
