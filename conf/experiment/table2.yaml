# @package _global_
# Paper Table 2: 1, 2 and 3 concatenated SC primitives with d = 3 (T = 30, 60, 90); MIQP against MCTS^U on
# the same tasks; a trial fails when no feasible plan is found within 60 s (both methods).
#   python -m contactplan +experiment=table2                      (5 trials; the paper ran 50: trials=50)
#   OMP_NUM_THREADS=1 python -m contactplan --multirun +experiment=table2 hydra/launcher=joblib \
#     hydra.launcher.n_jobs=2 job.shard=0,1 job.n_shards=2
#   python -m contactplan job=gather job.sweep_dir=<that multirun folder>
# The paper's trained "MCTS" row is added by config once a model exists (there is none yet): a method file
# conf/method/NAME.yaml with a model: node, and /method@job.methods.NAME: NAME here.
defaults:
  - /method@job.methods.miqp: miqp
  - /method@job.methods.mcts_u: mcts_u
  - override /job: compare
  - override /method: null      # the methods are job.methods; a top-level method.* override is refused
name: table2
trials: 5
problem:
  contact_duration: 3
job:
  tasks: [[SC], [SC, SC], [SC, SC, SC]]
  time_limit_s: 60.0
  methods:
    miqp:
      # The paper counts a solution of the MIQP as a success and reports its true residuals, which are
      # large (its Newton equation is a penalty, its torque a McCormick relaxation); so here: no bound on
      # the residuals of the MIQP's plans, in the solver's verdict and in the plan check (every other rule
      # of the plan format still holds). Delete the four *_tol lines to hold it to the MCTS's bounds.
      force_tol: 1000.0      # N
      torque_tol: 1000.0     # N·m
      solver:
        time_limit_s: 60.0
        force_tol: 1000.0    # N, worst step
        torque_tol: 1000.0   # N·m, worst step
    mcts_u:
      searcher:
        budget: 100000   # no budget: the 60 s decide, as in manip_long_horizon
        time_limit_s: 60.0
