# `trials` seeded tasks per group; a group is a list of concatenated primitives (S, SC, R, L, P).
name: benchmark
tasks:
  - [S]
  - [L]
  - [R]
  - [SC]
  - [P]
force_tol: 0.005
torque_tol: 0.0005
progress: true
objective: null
