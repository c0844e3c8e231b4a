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


def grasped_robot(sc: Scenario, sensors: Any) -> Any:
    """The scenario's MuJoCo robot with ``sensors`` (the sensor bank of the scenario's
    simulated robot, whose tapes feed it), the object grasped from its support and lifted to
    ``robot.start_position`` (3.5 s of simulated time before the run's clock starts)."""
    from mmtele.backends.mujoco_robot import MujocoRobot

    home = tuple(float(v) for v in sc.robot.start_position)
    robot = MujocoRobot(object_spec(sc), sensors, sc.dt, home=home)  # type: ignore[arg-type]
    robot.prepare(sc.operator.hold_width, sc.robot.gripper.force_max)
    return robot


def live_robot(sc: Scenario, robot: Any) -> Any:
    """The registry's builder (:mod:`mmtele.backends.registry`): :func:`grasped_robot` with
    the sensor bank of ``robot``, the scenario's simulated robot bundle."""
    return grasped_robot(sc, robot.sensors)


class MujocoSimulation:
    """A scenario's blocks with the MuJoCo robot; :meth:`run` as
    :meth:`mmtele.simulation.builder.Simulation.run` is called."""

    def __init__(self, sc: Scenario, keep: bool = False) -> None:
        from mmtele.simulation import build
        from mmtele.simulation.general import GeneralRun

        self.scenario = sc
        self.sim = build(sc, keep=keep)
        self.robot = grasped_robot(sc, self.sim.robot.sensors)
        self.general = GeneralRun(self.sim, robot=self.robot)

    @property
    def k(self) -> int:
        return self.general.k

    def counters(self) -> dict[str, Any]:
        out = self.sim.counters()
        out["backend"] = "mujoco"
        out["object_mass_kg"] = self.robot.object_mass()
        out["lift_slide_mm"] = 1e3 * self.robot.lift_slide  # down the pads in the lift
        return out

    def run(self, chunk_ticks: int = 4096, progress: Callable[[int], None] | None = None,
            sink: Callable[[NDArray[Any]], None] | None = None,
            frames_into: Path | None = None, view: bool = False) -> Any:
        """Run to the end (streamed to ``sink`` without ``keep``); with ``frames_into``, the
        stills of :mod:`mmtele.backends.mujoco_frames` are written there; with ``view``, the run
        is shown in MuJoCo's interactive viewer, paced to real time (closing the viewer does not
        stop the run)."""
        from mmtele.simulation.builder import RunResult

        hooks: list[Callable[[int], None]] = []
        strip = None
        if frames_into is not None:
            from mmtele.backends.mujoco_frames import FrameStrip, phase_ticks

            strip = FrameStrip(self.robot.m, phase_ticks(self.scenario))
            hooks.append(lambda k: strip.maybe(k, self.robot.d))
        viewer = _Viewer(self.robot, self.scenario.dt) if view else None
        if viewer is not None:
            hooks.append(viewer.tick)
        if hooks:
            def after_tick(k: int) -> None:
                for hook in hooks:
                    hook(k)

            self.general.after_tick = after_tick
        try:
            if self.sim.keep:
                wall = _timed(self.general.run)
            else:
                wall = self.general.run_streaming(progress, sink)
        finally:
            if viewer is not None:
                viewer.close()
        counters = self.counters()
        if strip is not None and frames_into is not None:
            name = strip.write(frames_into)
            counters["frames"] = name if name else f"not rendered: {strip.reason}"
        return RunResult(self.scenario, self.sim.record if self.sim.keep else
                         self.sim.record[:0], counters=counters, wall_s=wall)


class _Viewer:
    """MuJoCo's passive viewer on the robot's model and data, synchronised at about 60 Hz and
    paced so that simulated time does not run ahead of the wall clock."""

    EVERY = 16  # ticks between frames

    def __init__(self, robot: Any, dt: float) -> None:
        import time

        import mujoco.viewer

        self.robot, self.dt = robot, dt
        self.v = mujoco.viewer.launch_passive(robot.m, robot.d, show_left_ui=False,
                                              show_right_ui=False)
        self.t0 = time.perf_counter()

    def tick(self, k: int) -> None:
        import time

        if k % self.EVERY or not self.v.is_running():
            return
        ahead = k * self.dt - (time.perf_counter() - self.t0)
        if ahead > 0.0:
            time.sleep(ahead)
        self.v.sync()

    def close(self) -> None:
        self.v.close()


def _timed(f: Callable[[], Any]) -> float:
    import time

    t0 = time.perf_counter()
    f()
    return time.perf_counter() - t0


__all__ = ["MujocoSimulation", "grasped_robot", "object_spec"]
