# @package _global_
# Solo12 on stepping stones: one map (α = 0, 9 stones removed, goal about 0.35 m away), MCTS with the
# physics check, the plan executed in PyBullet (simulator=mujoco for MuJoCo).
#   python -m contactplan +experiment=stones_plan [seed=3] [simulator=mujoco]
defaults:
  - /simulator: pybullet
  - /checker: physics
  - override /job: stones_plan
  - override /problem: stepping_stones
  - override /robot: solo12
  - override /solver: centroidal_admm
  - _self_
name: stones_plan
searcher:
  budget: 50             # dynamic checks
  time_limit_s: 300.0
  rollout_depth: 1
  unvisited: greedy
  # UCB with the mean backup, c = 0.5: 17/20 (alpha 0) and 18/20 (randomised) maps executed, against
  # 15/20 and 16/20 with `backup: max, exploration: 0.05` (README "Results").
  backup: mean
  exploration: 0.5
  max_iterations: 10000000  # the budget (dynamic checks) and the time limit decide
