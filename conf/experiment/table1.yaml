# @package _global_
# Paper Table 1: single primitives S, L, R, SC, P with T = 10 (d = 1); MIQP against MCTS^U on the same tasks.
#   python -m contactplan +experiment=table1                      (10 trials; the paper ran 50: trials=50)
#   OMP_NUM_THREADS=1 python -m contactplan --multirun +experiment=table1 hydra/launcher=joblib \
#     hydra.launcher.n_jobs=2 job.shard=0,1 job.n_shards=2        (--multirun before the overrides)
#   python -m contactplan job=gather job.sweep_dir=<that multirun folder>
# A trained "learned MCTS" row is added by config once a model exists (there is none yet): a method file
# conf/method/NAME.yaml with a model: node, and /method@job.methods.NAME: NAME here.
defaults:
  - /method@job.methods.miqp: miqp
  - /method@job.methods.mcts_u: mcts_u
  - /method@job.methods.learned_mcts: learned_mcts   # the guide shipped in checkpoints/ (make guide)
  - override /job: compare
  - override /method: null      # the methods are job.methods; a top-level method.* override is refused
name: table1
trials: 10
problem:
  contact_duration: 1
job:
  tasks: [[S], [L], [R], [SC], [P]]
  methods:
    miqp:
      # The paper counts a solution of the MIQP as a success and reports its true residuals, which are
      # large (its Newton equation is a penalty, its torque a McCormick relaxation); so here: no bound on
      # the residuals of the MIQP's plans, in the solver's verdict and in the plan check (every other rule
      # of the plan format still holds). Delete the four *_tol lines to hold it to the MCTS's bounds.
      force_tol: 1000.0      # N
      torque_tol: 1000.0     # N·m
      solver:
        # Limits: branch-and-bound nodes decide (deterministic), 60 s is a safety net. 1000 nodes = 38 s at
        # the 26 nodes/s that SCIP reaches on a T = 10 model here (an S task solved to optimality: 779 nodes
        # in 29.8 s); the first solution of every T = 10 model came at the root node (1 node, 1.3-3.2 s; 15
        # tasks: python -m contactplan +experiment=table1 trials=3).
        node_limit: 1000
        time_limit_s: 60.0   # s, safety net (model building included)
        force_tol: 1000.0    # N, worst step
        torque_tol: 1000.0   # N·m, worst step
    mcts_u:
      searcher:
        budget: 100            # checks: decides (deterministic); those runs needed at most 18
        time_limit_s: 60.0     # s, safety net
    learned_mcts:
      searcher:
        budget: 100            # checks: decides (deterministic), as for MCTS^U
        time_limit_s: 60.0     # s, safety net
