# Several methods on the same `trials` seeded tasks per group, one table in the paper's layout.
# A method (conf/method/) is a searcher and a solver (and an optional model, a label and bounds):
#   python -m contactplan job=compare +method@job.methods.mcts_u=mcts_u +method@job.methods.miqp=miqp trials=2
# The experiments table1 and table2 set the paper's methods. Parallel trials: job.shard=0,1 job.n_shards=2
# in a joblib multirun, then job=gather job.sweep_dir=<the multirun folder>.
# Keys, defaults and units: CompareJobConfig in contactplan/jobs/compare.py (`--cfg job` prints them).
defaults:
  - /schema/job@_here_: compare
  - _self_
name: compare
