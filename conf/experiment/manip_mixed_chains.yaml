# @package _global_
# Chains of mixed primitives with d = 3, as in the paper's training tasks (SC+L, SC+P) and one step beyond
# (SC+L+P: lift, then pivot in the air); no plan within the time limit is a failure.
defaults:
  - override /job: benchmark
name: manip_mixed_chains
trials: 10
problem:
  contact_duration: 3
job:
  tasks: [[SC, L], [SC, P], [SC, L, P]]
method:
  searcher:
    budget: 100000
    time_limit_s: 30.0
