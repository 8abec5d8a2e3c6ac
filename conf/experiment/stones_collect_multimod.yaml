# @package _global_
# The multimod demonstrations (paper sec. 4.1.1, SPEC "Learning"): one map with no stone removed, one start,
# the diagonal goal two grid nodes ahead and two to the left, two plans (straight then left, left then
# straight), each executed 50 times with a perturbed initial state and contact points; a sample before
# every jump of the executions that reach the goal.
#   python -m contactplan +experiment=stones_collect_multimod [job.dataset_dir=PATH]
defaults:
  - /simulator: pybullet
  - /checker: physics
  - override /job: stones_collect
  - override /problem: stepping_stones
  - override /robot: solo12
  - override /method: stones_mcts
  - _self_
name: stones_collect_multimod
# Training seeds: apart from the seeds the policy experiments are evaluated on; never evaluate here.
seed: 3000
# The shipped policies' gait and search: their demonstrations ran at a 0.23 m CoM height, before the
# planner's defaults moved to 0.25 m, a 0.31 m gate reach, the gate's fallback and pruned failures
# (README "Solo12 on stepping stones"); collections and policy experiments keep them, their data's.
checker:
  gait:
    com_height: 0.23
problem:
  n_removed: 0
  gate_leg_reach: 0.30
  gate_fallback: null
  prune_failed: null
job:
  dataset: multimod
  dataset_dir: outputs/datasets/stones/multimod
  n_repeats: 50
