# @package _global_
# The feasibility classifier of the learned cube search (SPEC "Tree search"): trained on all states of a
# job=collect dataset (the unlabelled ones are ignored), split by task; BCE with the positives weighted by
# negatives / positives of the training split (class-balanced); Adam. SPEC's recipe is batch 128 and 300
# epochs; the dataset has some 450 000 labelled states, so batch 512 and early stopping (patience 2, at
# most 8 epochs).
#   python -m contactplan +experiment=manip_train_feasibility [job.dataset_dir=PATH] [job.export=FILE]
defaults:
  - override /job: train
  - override /model@job.model: feasibility
name: manip_train_feasibility
job:
  loss: feasibility
  batch_size: 512
  max_epochs: 8
  patience: 2
  lr: 0.001
