# @package _global_
# Paper Table 2 protocol: 1, 2, 3 concatenated SC primitives with d = 3; no plan in 60 s is a failure.
defaults:
  - override /job: benchmark
name: manip_long_horizon
trials: 10
problem:
  contact_duration: 3
job:
  tasks: [[SC], [SC, SC], [SC, SC, SC]]
method:
  searcher:
    budget: 100000
    time_limit_s: 60.0
