# @package _global_
# Ablation of the ADMM dynamics penalty rho of MCTS^U on the Table 1 protocol, across seeds (the MIQP row
# left out); then one table of medians and min/max over seeds:
#   OMP_NUM_THREADS=1 python -m contactplan +experiment=table1 +sweep=table1_admm_rho '~job.methods.miqp' \
#     hydra/launcher=joblib hydra.launcher.n_jobs=2
#   python -m contactplan job=gather job.sweep_dir=<that multirun folder>      (ablation.md, runs.md)
hydra:
  mode: MULTIRUN
  sweeper:
    params:
      job.methods.mcts_u.solver.rho: 0.3,1.0,3.0
      seed: 0,1
