# MCTS on stepping stones: UCB with the mean backup, c = 0.5, rollouts of depth 1, greedy expansion; each
# complete plan goes to the dynamic check (the checker group), which uses the centroidal ADMM. The mean
# backup executed 17/20 (alpha 0) and 18/20 (randomised) maps, against 15/20 and 16/20 with
# `method.searcher.backup=max method.searcher.exploration=0.05` (README "Results").
defaults:
  - /schema@_here_: method
  - /searcher@searcher: mcts
  - /solver@solver: centroidal_admm
  - _self_
label: MCTS
# Limits: the budget (dynamic checks) or the iterations end a search (both deterministic); the experiments'
# time_limit_s is a safety net. 1 000 000 iterations = the benchmark's former 90 s: the maps that ended at
# 90 s ran 1 180 382 and 1 037 229 iterations (alpha 0), 925 413, 1 078 970 and 361 615 (randomised; the last
# with three more runs on the 2 cores), i.e. 10-13 k it/s, 4 k under load; the 33 maps solved needed at most
# 9 484 iterations, the 2 that spent their 50 checks 4 423 and 3 290
# (python -m contactplan +experiment=stones_benchmark trials=20, 2026-12-15, this 2-core box).
searcher:
  budget: 50                 # dynamic checks
  rollout_depth: 1
  unvisited: greedy
  backup: mean
  exploration: 0.5
  max_iterations: 1000000
