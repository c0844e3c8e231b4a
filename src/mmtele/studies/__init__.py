"""Studies: many runs of the simulator, compared, and written to one report."""
