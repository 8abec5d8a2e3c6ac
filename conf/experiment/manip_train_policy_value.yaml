# @package _global_
# The policy-value network of the learned cube search (SPEC "Tree search"): trained on the positive
# (feasible) visited states of a job=collect dataset, split by task; cross-entropy of the masked policy
# against the normalised visits + value MSE; Adam, batch 128, 300 epochs.
#   python -m contactplan +experiment=manip_train_policy_value job.dataset_dir=PATH
# Measured (2-core CPU, 1 thread, beside another training): 300 epochs of /tmp/datasets_full (manip_collect
# with trials=20: 120 tasks, 96 train / 24 val; 10 224 / 2 064 feasible rows), 24 000 steps in 406 s
# (7 min). It overfits: val/loss is least at epoch 8 (0.667; val top-1 0.71, value MSE 0.034), the
# checkpoint kept; job.patience=30 stops it early.
# With job.weight_decay=0.0001 job.model.dropout=0.2 job.patience=30: stopped at epoch 47 (62 s), best
# epoch 16, the same val/loss 0.666 (top-1 0.72). On held-out tasks the policy is no better than uniform over
# the legal modes (val policy cross-entropy 0.633 vs 0.634; only the value beats a constant, 0.034 vs 0.056).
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
