"""The classic bilateral architectures (direct force reflection, wave variables, TDPA), each end's
state apart, as baselines for model-mediated teleoperation."""
