# Plan one task drawn from `seed` (or every task of `task_file`): plan files, a summary table, a plot.
# Keys, defaults and units: PlanJobConfig in contactplan/jobs/plan.py (`--cfg job` prints them).
defaults:
  - /schema/job@_here_: plan
  - _self_
name: plan
