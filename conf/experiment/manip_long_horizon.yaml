# @package _global_
# Paper Table 2 protocol: 1, 2, 3 concatenated SC primitives with d = 3; no plan in 60 s (here: in the
# iterations that match them, below) is a failure.
defaults:
  - override /job: benchmark
name: manip_long_horizon
trials: 10
problem:
  contact_duration: 3
job:
  tasks: [[SC], [SC, SC], [SC, SC, SC]]
# Limits: the iteration count decides (deterministic), the wall clock is a safety net. 2400 iterations = the
# paper's 60 s at 40 it/s, the rate of MCTS^U on 90-step (3-primitive, d = 3) cube tasks on this 2-core box
# lightly loaded (SC+L+P, see manip_mixed_chains.yaml); no search here comes near: with 60 s, 5 trials per
# row (python -m contactplan +experiment=manip_long_horizon trials=5) every search found a plan within 19
# iterations (0.76 s). 2400 iterations at the loaded 16 it/s take 150 s, inside the 240 s.
method:
  searcher:
    budget: 100000          # checks: no budget, the iterations decide
    max_iterations: 2400
    time_limit_s: 240.0     # s, safety net
