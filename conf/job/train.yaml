# A cube model trained on search data (job collect's shards), split by task; the best model by val/loss is
# <run_dir>/checkpoints/<model>.pt (contactplan.learning.checkpoint.load_checkpoint reloads it):
#   python -m contactplan job=train job.dataset_dir=PATH                       (the policy-value network)
#   python -m contactplan job=train model@job.model=feasibility job.dataset_dir=PATH   (the classifier)
#   python -m contactplan +experiment=manip_train_policy_value | manip_train_feasibility
# Keys, defaults and units: TrainJobConfig in contactplan/jobs/train.py (`--cfg job` prints them).
defaults:
  - /schema/job@_here_: train
  - /model@model: policy_value
  - _self_
name: train
