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
  # ~170 stances per node: the mean backup goes breadth first (README "Results"); max with c = 0.05
  # found a goal-reaching plan on 10/10 maps in 0.3-3.5 s, mean with c = 0.5 on 9/10 in up to 20 s.
  backup: max
  exploration: 0.05
  max_iterations: 10000000  # the budget (dynamic checks) and the time limit decide
