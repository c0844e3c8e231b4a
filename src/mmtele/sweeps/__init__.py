"""Sweeps: many runs of one scenario over axes of its keys, on Dask (``mmtele sweep``).

- :mod:`mmtele.sweeps.spec`: the sweep spec, validated like a scenario, and its runs.
- :mod:`mmtele.sweeps.runner`: the runs on ``dask.distributed``, resumable, into one table.
- :mod:`mmtele.sweeps.table`: a run's metrics flattened into a row.
- :mod:`mmtele.sweeps.report`: each metric against each swept key, with the spread over seeds.
"""
