# @package _global_
# The MLP locomotion policy (SPEC "Learning", paper App. B) on a stepping-stone dataset of job=collect
# (default multimod, about 700 samples; point job.dataset_dir at outputs/datasets/stones/multigoal for the
# 52 224 of multigoal), split by map (a one-map dataset such as multimod: by perturbed run); the stones are
# reshuffled in every batch; MSE of the 8 foot targets; AdamW.
#   python -m contactplan +experiment=stones_train_mlp [job.dataset_dir=PATH] [job.export=FILE]
# Sizes: batch 64, 300 epochs with early stopping (patience 40); the MLP is 35 736 parameters, so an epoch
# of multimod's ~560 training samples is 9 steps: the whole run fits in a few minutes on 2 CPU cores.
defaults:
  - override /job: train
  - override /model@job.model: mlp
name: stones_train_mlp
job:
  loss: stance_regression
  dataset_dir: outputs/datasets/stones/multimod
  batch_size: 64
  max_epochs: 300
  patience: 40
  lr: 0.001
  weight_decay: 0.0001
