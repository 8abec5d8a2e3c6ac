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
  exploration: 0.5
