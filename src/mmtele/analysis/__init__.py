"""Metrics, spectra and reports of runs (DESIGN.md section 9). Plotting lives in
:mod:`mmtele.analysis.report` only; the metrics import no plotting library."""
