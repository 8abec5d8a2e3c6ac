# @package _global_
# Chains of mixed primitives with d = 3, as in the paper's training tasks (SC+L, SC+P) and one step beyond
# (SC+L+P: lift, then pivot in the air); no plan within the limits (below) is a failure.
defaults:
  - override /job: benchmark
name: manip_mixed_chains
trials: 10
problem:
  contact_duration: 3
job:
  tasks: [[SC, L], [SC, P], [SC, L, P]]
# Limits: the iteration count decides (deterministic: a trial ends the same on any machine); the wall clock
# is a safety net. 1200 iterations = the 30 s of the README's protocol at 40 it/s, the rate of SC+L+P
# searches on this 2-core box when lightly loaded (39-42 it/s; 16-26 it/s with 3 runs on the 2 cores):
#   OMP_NUM_THREADS=1 python -m contactplan +experiment=manip_mixed_chains 'job.tasks=[[SC,L,P]]' trials=10
# (with the former limits budget 100000, 30 s: 4 of 10 ended at 30 s after 479-794 iterations; the 6 found
# needed 9-562 iterations). 1200 iterations at the loaded 16 it/s take 75 s, inside the 120 s. With these
# limits (trials=6, two runs at once): the same 6 plans in both, all found, after 81-1184 iterations, 7-69 s.
method:
  searcher:
    budget: 100000          # checks: no budget, the iterations decide
    max_iterations: 1200
    time_limit_s: 120.0     # s, safety net
