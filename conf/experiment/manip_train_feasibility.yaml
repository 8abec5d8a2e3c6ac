# @package _global_
# The feasibility classifier of the learned cube search (SPEC "Tree search"): trained on all visited states
# of a job=collect dataset (the unlabelled ones are ignored), split by task; BCE with the positives weighted
# by negatives / positives of the training split (class-balanced); Adam, batch 128, 300 epochs.
#   python -m contactplan +experiment=manip_train_feasibility job.dataset_dir=PATH
# Measured: MEASURED
defaults:
  - override /job: train
  - override /model@job.model: feasibility
name: manip_train_feasibility
job:
  loss: feasibility
  batch_size: 128
  max_epochs: 300
  lr: 0.001
