# MCTS on stepping stones: UCB with the mean backup, c = 0.5, rollouts of depth 1, greedy expansion (the
# problem ranks stances by their distance along the stance graph, problem.reward); each complete plan passes
# the gate (problem.gate) and goes to the dynamic check (the checker group), which uses the centroidal ADMM.
# With the previous straight-line search the mean backup executed 17/20 (alpha 0) and 18/20 (randomised)
# maps, against 15/20 and 16/20 with `method.searcher.backup=max method.searcher.exploration=0.05`.
defaults:
  - /schema@_here_: method
  - /searcher@searcher: mcts
  - /solver@solver: centroidal_admm
  - _self_
label: MCTS
# Limits: the budget (dynamic checks) or the iterations end a search (both deterministic); the experiments'
# time_limit_s is a safety net. 1 000 000 iterations = the benchmark's former 90 s at 10-13 k it/s (measured
# with the straight-line search, 2026-12-15, this 2-core box); the graph search also prunes every stance from
# which the goal is beyond the horizon.
searcher:
  budget: 50                 # dynamic checks
  rollout_depth: 1
  unvisited: greedy
  backup: mean
  exploration: 0.5
  max_iterations: 1000000
