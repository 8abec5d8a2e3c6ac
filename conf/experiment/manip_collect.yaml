# @package _global_
# Training data for the learned guides of the cube search (paper Appendix B): MCTS^U on seeded tasks of one
# and two primitives with d = 3, searching on after the first feasible plan until it has checked 200
# candidate sequences; every visited state is a sample (job collect). The paper's size: trials=... per
# group over more groups; this default collects on a 2-core machine in minutes.
#   python -m contactplan +experiment=manip_collect [trials=N] [job.dataset_dir=PATH]
defaults:
  - override /job: collect
name: manip_collect
# Training seeds: apart from the seeds tables are evaluated on (0 and the hidden ones); never evaluate here.
seed: 1000
trials: 25
job:
  # more of the chains whose feasible plans are rare (MCTS^U found 1-3 per L+P task in its 200 checks): the
  # lift's last segments and the pivot in the air are the states a longer chain (SC+L+P) reaches
  group_trials: {L+P: 75, SC+L: 40, SC+P: 40}
problem:
  contact_duration: 3
method:
  searcher:
    budget: 200            # checked candidate sequences per task
    stop_at_first: false   # go on after the first feasible plan
    keep_trace: true       # the tree and the checks are the data
    max_iterations: 20000
    time_limit_s: 300.0
