# Weights & Biases, offline by default into <run_dir>/wandb/offline-run-*; upload later with `wandb sync`.
name: wandb
project: contactplan
mode: offline
tags: []
group: null
