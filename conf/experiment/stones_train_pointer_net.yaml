# @package _global_
# The Pointer-Network locomotion policy (SPEC "Learning", paper App. B) on a stepping-stone dataset of
# job=collect (default multimod; outputs/datasets/stones/multigoal for multigoal), split by map (multimod:
# by perturbed run); the stones are reshuffled in every batch (an LSTM over them depends on the order);
# cross-entropy of the 8 pointers (teacher forcing), validation accuracies by greedy decoding; AdamW.
#   python -m contactplan +experiment=stones_train_pointer_net [job.dataset_dir=PATH] [job.export=FILE]
# Sizes: batch 64, at most 400 epochs with early stopping (patience 30). Validation accuracies are on the
# validation batches' shuffled stone orders (the order the training saw; the stored grid order is not one).
# Measured times and losses: the README ("Learning: contact plans for Solo12").
defaults:
  - override /job: train
  - override /model@job.model: pointer_net
name: stones_train_pointer_net
job:
  loss: pointer
  dataset_dir: outputs/datasets/stones/multimod
  batch_size: 64
  max_epochs: 400
  patience: 30
  lr: 0.003
  weight_decay: 0.0001
