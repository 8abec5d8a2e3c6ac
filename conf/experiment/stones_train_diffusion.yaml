# @package _global_
# The diffusion locomotion policy (SPEC "Learning", paper App. B: U-Net1D 64/128/256, T = 50 squared-cosine
# DDPM, ε-prediction, DDIM sampling in 15 steps, targets normalised to [-1, 1]) on a stepping-stone dataset
# of job=collect (default multimod; outputs/datasets/stones/multigoal for multigoal), split by map
# (multimod: by perturbed run); the stones reshuffled in every batch. SPEC's recipe: AdamW, an EMA of the
# weights (validation and the checkpoint use it), a cosine learning rate after a linear warm-up.
#   python -m contactplan +experiment=stones_train_diffusion [job.dataset_dir=PATH] [job.export=FILE]
# Sizes: batch 64, 600 epochs (no early stopping: the ε-MSE is noisy and the EMA lags), peak lr 1e-3.
# Measured times and losses: the README ("Learning: contact plans for Solo12").
defaults:
  - override /job: train
  - override /model@job.model: unet1d
name: stones_train_diffusion
job:
  loss: diffusion
  dataset_dir: outputs/datasets/stones/multimod
  batch_size: 64
  max_epochs: 600
  lr: 0.001
  weight_decay: 0.000001
  warmup_steps: 100
  ema_decay: 0.995
