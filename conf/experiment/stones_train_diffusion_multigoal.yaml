# @package _global_
# The diffusion locomotion policy of the static and dynamic environments and of searcher=policy's default
# checkpoint: stones_train_diffusion's model and recipe on the multigoal demonstrations (split by map), with
# batch 128 and 150 epochs (on the shipped 240 maps about 19 800 steps).
#   python -m contactplan +experiment=stones_train_diffusion_multigoal [job.dataset_dir=PATH] [job.export=FILE]
defaults:
  - stones_train_diffusion
  - _self_
name: stones_train_diffusion_multigoal
job:
  dataset_dir: outputs/datasets/stones/multigoal
  batch_size: 128
  max_epochs: 150
