# @package _global_
# The feasibility classifier of the learned cube search (SPEC "Tree search"): trained on all visited states
# of a job=collect dataset (the unlabelled ones are ignored), split by task; BCE with the positives weighted
# by negatives / positives of the training split (class-balanced); Adam, batch 128, 300 epochs.
#   python -m contactplan +experiment=manip_train_feasibility job.dataset_dir=PATH
# Measured (2-core CPU, 1 thread, beside another training): 300 epochs of /tmp/datasets_full (manip_collect
# with trials=20: 120 tasks, 96 train / 24 val; 15 427 / 3 483 rows, unlabelled ones ignored), 36 300 steps
# in 372 s (6 min). It overfits: val/loss is least at epoch 18 (0.362; val balanced accuracy 0.757), the
# checkpoint kept; job.patience=30 stops it early.
# With job.weight_decay=0.0001 job.model.dropout=0.2 job.patience=30: stopped at epoch 67 (72 s), best
# epoch 36, val/loss 0.337, val balanced accuracy 0.766.
defaults:
  - override /job: train
  - override /model@job.model: feasibility
name: manip_train_feasibility
job:
  loss: feasibility
  batch_size: 128
  max_epochs: 300
  lr: 0.001
