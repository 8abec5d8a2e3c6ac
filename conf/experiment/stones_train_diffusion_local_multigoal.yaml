# @package _global_
# stones_train_diffusion_multigoal with the U-Net's local view (model unet1d local_stones: each noisy target
# also gets its offsets to its 4 nearest available stones) and stone dropout (job.stone_dropout: each
# training batch masks a fifth of the stones that the demonstration does not need), neither the paper's:
# for maps and removals the demonstrations do not show.
#   python -m contactplan +experiment=stones_train_diffusion_local_multigoal [job.dataset_dir=PATH]
# Measured times and losses: the README ("Learning: contact plans for Solo12").
defaults:
  - stones_train_diffusion_multigoal
  - _self_
name: stones_train_diffusion_local_multigoal
job:
  stone_dropout: 0.2
  model:
    local_stones: 4
