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
searcher:
  budget: 50                 # dynamic checks
  rollout_depth: 1
  unvisited: greedy
  backup: mean
  exploration: 0.5
  max_iterations: 10000000   # the budget (dynamic checks) and the time limit decide
