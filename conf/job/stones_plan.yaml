# One stepping-stone map from `seed` (or `task_file`): search, execute, write the plan and figures.
# Keys, defaults and units: StonesPlanJobConfig in contactplan/jobs/stones_plan.py (`--cfg job` prints them).
defaults:
  - /schema/job@_here_: stones_plan
  - _self_
name: stones_plan
