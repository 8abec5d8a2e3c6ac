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
  - override /method: stones_mcts
  - _self_
name: stones_plan
method:
  searcher:
    # 3 000 000 iterations = the former 300 s at the measured 10-13 k it/s (conf/method/stones_mcts.yaml);
    # the wall clock is a safety net
    max_iterations: 3000000
    time_limit_s: 900.0
