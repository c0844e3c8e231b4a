"""Runs: the builder that assembles a scenario's blocks, and the loop that steps them."""

from mmtele.experiment.builder import RunResult, Simulation, build

__all__ = ["RunResult", "Simulation", "build"]
