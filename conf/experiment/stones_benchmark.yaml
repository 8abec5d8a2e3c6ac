# @package _global_
# The search's success rate and time to the first feasible plan on `trials` seeded maps per setting.
#   python -m contactplan +experiment=stones_benchmark trials=20
defaults:
  - /simulator: pybullet
  - /checker: physics
  - override /job: stones_benchmark
  - override /problem: stepping_stones
  - override /robot: solo12
  - override /method: stones_mcts
  - _self_
name: stones_benchmark
trials: 20
method:
  searcher:
    time_limit_s: 90.0
