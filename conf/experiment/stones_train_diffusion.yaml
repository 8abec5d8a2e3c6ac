# @package _global_
# The diffusion locomotion policy (SPEC "Learning", paper App. B: U-Net1D 64/128/256, T = 50 squared-cosine
# DDPM, ε-prediction, DDIM sampling in 15 steps, targets normalised to [-1, 1]) on a stepping-stone dataset
# of job=collect (default multimod; outputs/datasets/stones/multigoal for multigoal), split by map
# (multimod: by perturbed run); the stones reshuffled in every batch. SPEC's recipe: AdamW, an EMA of the
# weights (validation and the checkpoint use it), a cosine learning rate after a linear warm-up.
#   python -m contactplan +experiment=stones_train_diffusion [job.dataset_dir=PATH] [job.export=FILE]
# Sizes: batch 64, 600 epochs (no early stopping: the ε-MSE is noisy and the EMA lags), peak lr 1e-3.
# Measured on the multimod dataset of 500 samples (400 train / 100 val, split by run) on 2 shared CPU cores
# (load about 3): 600 epochs, 4 200 steps in 1 045 s, val/loss (ε-MSE of the EMA model) 0.015; with it the
# multimod experiment went to the goal in 20 of 20 runs, 13 by one demonstrated plan and 7 by the other.
# 300 epochs: val/loss 0.017, samples 11.5 mm from the nearest stone on average; lr 3e-4 and 200 epochs:
# val/loss 0.028, 10 of 20 multimod runs at the goal.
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
