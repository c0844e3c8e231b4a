"""The simulation: the builder (:mod:`~mmtele.simulation.builder`), the loop as a wiring table
(:mod:`~mmtele.simulation.loop`), and the recorders that fill the record
(:mod:`~mmtele.simulation.recorders`; its column table is :mod:`mmtele.record`).

``build``, ``simulate``, ``Simulation`` and ``RunResult`` are loaded on first use: the record's
column table is read by processes that never simulate (the analysis of ``mmtele run``, which
waits while a child process simulates), and they need not load numba."""

from typing import Any

__all__ = ["RunResult", "Simulation", "build", "simulate"]


def __getattr__(name: str) -> Any:
    if name in __all__:
        from mmtele.simulation import builder

        return getattr(builder, name)
    raise AttributeError(f"module 'mmtele.simulation' has no attribute {name!r}")
