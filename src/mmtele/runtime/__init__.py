"""The live runtime: what crosses a real network between the operator side and the robot side."""
