# Weights & Biases, offline by default into <run_dir>/wandb/offline-run-*; upload later with `wandb sync`.
# Keys (project, mode, tags, group, init): WandbLoggerConfig in contactplan/loggers/wandb_logger.py.
defaults:
  - /schema/logger@_here_: wandb
  - _self_
name: wandb
