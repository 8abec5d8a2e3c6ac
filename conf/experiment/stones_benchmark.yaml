# @package _global_
# The search's success rate and time to the first feasible plan on `trials` seeded maps per setting.
#   python -m contactplan +experiment=stones_benchmark trials=20
# Writes summary, timing (reach_s, gate_s, physics_rtf, ...), trials and gate (the gate's confusion matrix
# against physics; job.gate_audit rejected plans per map also run in physics, outside the timed search).
# A map no plan can reach is reported `unreachable` with its reason, before any search.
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
    # the budget (50 checks) and max_iterations (1 000 000 = the former 90 s, conf/method/stones_mcts.yaml)
    # decide; 1 000 000 iterations take 77-100 s at 10-13 k it/s, 250 s at the 4 k it/s of a loaded box
    time_limit_s: 300.0
