# @package _global_
# Recovery demonstrations (ours, not the paper's): the multigoal maps, goals and first MCTS plans, each plan
# executed with perturbations while two of its stones vanish before every jump (the dynamic environment of
# sec. 4.1.2, on the training maps); whenever a stone of the plan followed is gone, MCTS searches again
# from the current stance and the run follows the new plan. A sample before every jump of the runs that
# reach the goal, as in the multigoal data (the stone mask: the stones left).
#   python -m contactplan +experiment=stones_collect_recovery [job.first_map=M job.n_maps=N]
defaults:
  - stones_collect_multigoal
  - _self_
name: stones_collect_recovery
job:
  dataset: recovery
  dataset_dir: outputs/datasets/stones/recovery
  n_maps: 40
  n_goals: 4
  n_paths: 1
  n_repeats: 4
  removed_per_jump: 2
