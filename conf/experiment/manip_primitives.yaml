# @package _global_
# Paper Table 1 protocol: single primitives, T = 10 (d = 1), 50 trials per primitive, budget 100.
defaults:
  - override /job: benchmark
name: manip_primitives
trials: 50
problem:
  contact_duration: 1
job:
  tasks: [[S], [L], [R], [SC], [P]]
method:
  searcher:
    budget: 100
    time_limit_s: 60.0
