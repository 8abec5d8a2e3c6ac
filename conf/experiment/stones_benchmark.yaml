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
  time_limit_s: 90.0
  rollout_depth: 1
  unvisited: greedy
  # UCB with the mean backup, c = 0.5: 17/20 (alpha 0) and 18/20 (randomised) maps executed, against
  # 15/20 and 16/20 with `backup: max, exploration: 0.05` (README "Results").
  backup: mean
  exploration: 0.5
  max_iterations: 10000000  # the budget (dynamic checks) and the time limit decide
