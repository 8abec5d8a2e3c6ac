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
# Limits: the budget (100 checks, deterministic) decides; 60 s is a safety net that it never reaches (a check
# costs 2-15 ms; the searches of `+experiment=table1 trials=3` found a plan within 18 checks, 0.16 s).
method:
  searcher:
    budget: 100
    time_limit_s: 60.0      # s, safety net
