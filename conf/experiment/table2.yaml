# @package _global_
# Paper Table 2: 1, 2 and 3 concatenated SC primitives with d = 3 (T = 30, 60, 90); MIQP against MCTS^U on
# the same tasks; a trial fails when no feasible plan is found within the paper's 60 s, here the counts
# measured to match them (below).
#   python -m contactplan +experiment=table2                      (5 trials; the paper ran 50: trials=50)
#   OMP_NUM_THREADS=1 python -m contactplan --multirun +experiment=table2 hydra/launcher=joblib \
#     hydra.launcher.n_jobs=2 job.shard=0,1 job.n_shards=2
#   python -m contactplan job=gather job.sweep_dir=<that multirun folder>
# The paper's trained "MCTS" row is added by config once a model exists (there is none yet): a method file
# conf/method/NAME.yaml with a model: node, and /method@job.methods.NAME: NAME here.
defaults:
  - /method@job.methods.miqp: miqp
  - /method@job.methods.mcts_u: mcts_u
  - /method@job.methods.learned_mcts: learned_mcts   # the guide shipped in checkpoints/ (make guide)
  - override /job: compare
  - override /method: null      # the methods are job.methods; a top-level method.* override is refused
name: table2
trials: 5
problem:
  contact_duration: 3
# Limits: the paper's 60 s become counts that decide the same on any machine (measured on this 2-core box:
#   python -m contactplan +experiment=table2 trials=3; the MIQP alone with '~job.methods.mcts_u'), the wall
# clocks are safety nets, and no plan counts as late (job.time_limit_s: null; it was 60 s).
job:
  tasks: [[SC], [SC, SC], [SC, SC, SC]]
  time_limit_s: null
  methods:
    miqp:
      # The paper counts a solution of the MIQP as a success and reports its true residuals, which are
      # large (its Newton equation is a penalty, its torque a McCormick relaxation); so here: no bound on
      # the residuals of the MIQP's plans, in the solver's verdict and in the plan check (every other rule
      # of the plan format still holds). Delete the four *_tol lines to hold it to the MCTS's bounds.
      force_tol: 1000.0      # N
      torque_tol: 1000.0     # N·m
      solver:
        # 25 nodes: the two 1-SC solves that branched found their first solution at node 21 (40.9 s) and 25
        # (57.7 s), about 2.3 s per node with other runs on both cores (19.3 s and 27.7 s, the same nodes, in
        # a rerun with node_limit 25 and 'job.tasks=[[SC]]'); the others stopped at the root node. The root
        # has no deterministic limit in SCIP: one 2-SC model spent the whole 60 s there (1 node), and SCIP
        # aborted or hung on 3 of the 6 larger models (crashed); the 120 s decide those.
        node_limit: 25
        time_limit_s: 120.0  # s, safety net (model building included)
        force_tol: 1000.0    # N, worst step
        torque_tol: 1000.0   # N·m, worst step
    mcts_u:
      searcher:
        budget: 100000         # checks: no budget; the iterations decide, as in manip_long_horizon
        max_iterations: 2400   # = 60 s at 40 it/s (see manip_long_horizon.yaml); 19 at most were needed
        time_limit_s: 240.0    # s, safety net
    learned_mcts:
      searcher:
        budget: 100000         # checks: no budget; the iterations decide, as for MCTS^U
        max_iterations: 2400
        time_limit_s: 240.0    # s, safety net
