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
  exploration: 0.5
