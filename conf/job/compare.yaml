# Several methods on the same `trials` seeded tasks per group, one table in the paper's layout.
# A method is a searcher and a solver composed from their groups (and an optional model and label):
#   python -m contactplan job=compare +searcher@job.methods.mcts_u.searcher=mcts \
#     +solver@job.methods.mcts_u.solver=object_admm trials=2
# The experiments table1 and table2 set the paper's methods. Parallel trials: job.shard=0,1 job.n_shards=2
# in a joblib multirun, then job=gather job.sweep_dir=<the multirun folder>.
name: compare
tasks:
  - [S]
  - [L]
  - [R]
  - [SC]
  - [P]
methods: {}
force_tol: 0.005     # N, mean force residual of a valid plan (a method may set its own force_tol)
torque_tol: 0.0005   # N·m, mean torque residual (a method may set its own torque_tol)
time_limit_s: null   # s: a plan found later than this counts as a failure (null: the searchers' limits only)
shard: 0             # this run does the trials t with t % n_shards == shard
n_shards: 1
progress: true
objective: null
