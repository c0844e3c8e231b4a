"""Metrics, spectra and reports of runs (docs/design.md, "Metrics"). Plotting lives in
:mod:`mmtele.analysis.report` only; the metrics import no plotting library."""
