# @package _global_
# The search's success rate and time to the first feasible plan on `trials` seeded maps per setting.
#   python -m contactplan +experiment=stones_benchmark trials=20
defaults:
  - /simulator: pybullet
  - /checker: physics
  - override /job: stones_benchmark
  - override /problem: stepping_stones
  - override /robot: solo12
  - override /solver: centroidal_admm
  - _self_
name: stones_benchmark
trials: 20
searcher:
  budget: 50
  time_limit_s: 300.0
  rollout_depth: 1
  unvisited: greedy
  # ~170 stances per node: the mean backup goes breadth first (README "Results"); max with c = 0.05
  # found a goal-reaching plan on 10/10 maps in 0.3-3.5 s, mean with c = 0.5 on 9/10 in up to 20 s.
  backup: max
  exploration: 0.05
  max_iterations: 10000000  # the budget (dynamic checks) and the time limit decide
