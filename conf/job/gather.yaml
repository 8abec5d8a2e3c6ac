# Tables of a multirun folder: one row per sub-run, shards merged into one comparison table, ablations over
# seeds (median, min, max). Example:
#   python -m contactplan job=gather job.sweep_dir=outputs/compare/table1/multirun_2026-01-01_12-00-00
# Keys, defaults and units: GatherJobConfig in contactplan/jobs/gather.py (`--cfg job` prints them).
defaults:
  - /schema/job@_here_: gather
  - _self_
name: gather
