# The diffusion locomotion policy (models/unet1d.py; paper App. B): a conditional U-Net1D (64/128/256) that
# denoises the 8 foot targets, conditioned by one-head attention of [state, goal] over the stones; DDPM with
# T = 50 (squared cosine), DDIM sampling in 15 steps; 2 639 187 parameters (the paper states 2 639 207: see
# UNet1D's docstring). Its parameters and defaults are UNet1DConfig there; job=train sets target_low /
# target_high from the training data. Trained by +experiment=stones_train_diffusion. local_stones: k > 0
# (not the paper's; +experiment=stones_train_diffusion_local) adds each noisy target's offsets to its k
# nearest available stones to the U-Net's input.
defaults:
  - /schema/model/unet1d@_here_
  - _self_
name: unet1d
