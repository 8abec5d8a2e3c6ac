"""Experiment loggers, one registered logger per module: ``none`` and ``wandb`` (offline by default)."""
