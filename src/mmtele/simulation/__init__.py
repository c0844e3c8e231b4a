"""The simulation: the builder (:mod:`~mmtele.simulation.builder`), the loop as a wiring table
(:mod:`~mmtele.simulation.loop`), and the record (:mod:`~mmtele.simulation.record`)."""

from mmtele.simulation.builder import RunResult, Simulation, build

__all__ = ["RunResult", "Simulation", "build"]
