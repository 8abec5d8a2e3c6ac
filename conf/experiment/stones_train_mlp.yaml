# @package _global_
# The MLP locomotion policy (SPEC "Learning", paper App. B) on a stepping-stone dataset of job=collect
# (default multimod, about 700 samples; point job.dataset_dir at outputs/datasets/stones/multigoal for the
# 52 224 of multigoal), split by map (a one-map dataset such as multimod: by perturbed run); the stones are
# reshuffled in every batch; MSE of the 8 foot targets; AdamW.
#   python -m contactplan +experiment=stones_train_mlp [job.dataset_dir=PATH] [job.export=FILE]
# Sizes: batch 64, at most 300 epochs with early stopping (patience 40). With the stones reshuffled an MLP
# cannot use them (it reads them by position): it regresses the stances from the feet and goal alone.
# Measured times and losses: the README ("Learning: contact plans for Solo12").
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
