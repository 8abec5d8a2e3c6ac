# @package _global_
# stones_train_diffusion_multigoal's model and recipe on the multigoal demonstrations and the recovery
# demonstrations of the same maps (+experiment=stones_collect_recovery; ours, not the paper's): the policy
# also sees what MCTS does when stones of its plan vanish. The maps are split as the multigoal data's; the
# recovery samples (about one in twenty) are in each epoch four times.
#   python -m contactplan +experiment=stones_train_diffusion_recovery [job.export=FILE]
defaults:
  - stones_train_diffusion_multigoal
  - _self_
name: stones_train_diffusion_recovery
job:
  extra_dataset_dirs: [outputs/datasets/stones/recovery]
  extra_dataset_repeats: 4
