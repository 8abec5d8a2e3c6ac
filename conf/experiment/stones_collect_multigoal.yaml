# @package _global_
# The multigoal demonstrations (paper sec. 4.1.2, SPEC "Learning"): maps with 12 stones removed and alpha = 0,
# several goals per map, several distinct MCTS plans per goal, each executed with perturbations; a sample
# before every jump of the executions that reach the goal. This default (30 maps, 6 goals, 3 paths, 3
# repeats) collects on a 2-core machine within the hour; the paper's size:
#   job.n_maps=80 job.n_goals=8 job.n_paths=3 job.n_repeats=5
#   python -m contactplan +experiment=stones_collect_multigoal [job.dataset_dir=PATH]
defaults:
  - /simulator: pybullet
  - /checker: physics
  - override /job: stones_collect
  - override /problem: stepping_stones
  - override /robot: solo12
  - override /method: stones_mcts
  - _self_
name: stones_collect_multigoal
# Training seeds: apart from the seeds the policy experiments are evaluated on; never evaluate here.
seed: 3000
# The shipped policies' gait and search: their demonstrations ran at a 0.23 m CoM height, before the
# planner's defaults moved to 0.25 m, a 0.31 m gate reach, the gate's fallback and pruned failures
# (README "Solo12 on stepping stones"); collections and policy experiments keep them, their data's.
checker:
  gait:
    com_height: 0.23
problem:
  n_removed: 12
  alpha_xy: 0.0
  alpha_h: 0.0
  gate_leg_reach: 0.30
  gate_fallback: null
  prune_failed: null
job:
  dataset: multigoal
  dataset_dir: outputs/datasets/stones/multigoal
  n_maps: 30
  n_goals: 6
method:
  searcher:
    # a goal the search has not solved in 15 checks is left out (50, the benchmark's, spent half the
    # collection's time on goals it then did not solve either)
    budget: 15
    time_limit_s: 300.0
