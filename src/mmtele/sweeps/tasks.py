"""What a sweep's run computes: its task.

``metrics`` (the default) runs the scenario as ``mmtele run`` does and returns its
``metrics.json``. The studies' tasks run it in the worker's memory and return their own
figures (JSON-able), which the study assembles into its report:

- ``estimators.case``: one estimator on one case, its figures against the truth and the bound
  (:func:`mmtele.studies.estimators.case_task`);
- ``estimators.efficiency``: one seed's final estimates, and the Cramer-Rao bound of its data;
- ``estimators.references``: mmtele's RLS, padasip's and statsmodels' on one run's data,
  against batch least squares;
- ``estimators.mujoco``: one MuJoCo case (:mod:`mmtele.studies.mujoco_cases`; the mujoco extra);
- ``delay.case``: one architecture at one delay, its teleoperation metrics
  (:func:`mmtele.studies.delay.case_task`).

A task is named in the spec, never imported from it: only these run.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from typing import Any

TASKS: dict[str, str] = {
    "metrics": "",
    "estimators.case": "mmtele.studies.estimators:case_task",
    "estimators.efficiency": "mmtele.studies.estimators:efficiency_task",
    "estimators.references": "mmtele.studies.estimators:references_task",
    "estimators.mujoco": "mmtele.studies.mujoco_cases:case_task",
    "delay.case": "mmtele.studies.delay:case_task",
}
"""Task name -> ``module:function`` (``function(scenario, values) -> dict``)."""


def task_function(name: str) -> Callable[..., dict[str, Any]]:
    """The function of a study's task (``metrics`` has none: the runner runs it)."""
    module, _, function = TASKS[name].partition(":")
    fn: Callable[..., dict[str, Any]] = getattr(importlib.import_module(module), function)
    return fn


__all__ = ["TASKS", "task_function"]
