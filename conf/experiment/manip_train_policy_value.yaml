# @package _global_
# The policy-value network of the learned cube search (SPEC "Tree search"): trained on the positive
# (feasible) states of a job=collect dataset, split by task; cross-entropy of the masked policy against the
# next modes of the feasible checked plans below each state (job.policy_target=policy: SPEC's normalised
# visits) + value MSE; Adam. SPEC's recipe is batch 128 and 300 epochs; on this data the validation loss
# stops improving within a few epochs, so batch 256 and early stopping (patience 3, at most 15 epochs).
#   python -m contactplan +experiment=manip_train_policy_value [job.dataset_dir=PATH] [job.export=FILE]
defaults:
  - override /job: train
  - override /model@job.model: policy_value
name: manip_train_policy_value
job:
  loss: policy_value
  batch_size: 256
  max_epochs: 15
  patience: 3
  lr: 0.001
  value_weight: 1.0
