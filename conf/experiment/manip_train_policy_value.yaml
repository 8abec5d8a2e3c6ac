# @package _global_
# The policy-value network of the learned cube search (SPEC "Tree search"): trained on the positive
# (feasible) visited states of a job=collect dataset, split by task; cross-entropy of the masked policy
# against the normalised visits + value MSE; Adam, batch 128, 300 epochs.
#   python -m contactplan +experiment=manip_train_policy_value job.dataset_dir=PATH
# Measured: MEASURED
defaults:
  - override /job: train
  - override /model@job.model: policy_value
name: manip_train_policy_value
job:
  loss: policy_value
  batch_size: 128
  max_epochs: 300
  lr: 0.001
  value_weight: 1.0
