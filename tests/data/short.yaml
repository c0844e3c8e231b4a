# A 12 s version of paper.yaml for end-to-end tests: a fast and a slow segment, short windows.
base: paper
name: short
duration: 12 s
operator:
  motion:
    - {start: 1 s, duration: 5 s, frequency: 0.5 Hz, amplitude: [75 mm, 75 mm], phase: [0.0, 1.5708]}
    - {start: 6.5 s, duration: 5 s, frequency: 0.2 Hz, amplitude: [75 mm, 75 mm], phase: [0.0, 1.5708]}
analysis:
  inertial_windows: {fast: [3 s, 6 s], slow: [7 s, 11 s]}
  flexible_windows: {fast: [1 s, 6 s], slow: [7 s, 11 s]}
