# @package _global_
# stones_train_diffusion with the U-Net's local view (not the paper's): each noisy target also gets its
# offsets to its 4 nearest available stones as U-Net input channels (model unet1d local_stones), so that
# the denoiser sees where the stones are around the foothold it is heading for.
#   python -m contactplan +experiment=stones_train_diffusion_local [job.dataset_dir=PATH] [job.export=FILE]
# Measured times and losses: the README ("Learning: contact plans for Solo12").
defaults:
  - stones_train_diffusion
  - _self_
name: stones_train_diffusion_local
job:
  model:
    local_stones: 4
