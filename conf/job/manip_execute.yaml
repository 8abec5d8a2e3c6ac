# Plan cube tasks (or read job.plan_files) and execute each plan with the two fingers in PyBullet and MuJoCo,
# open and closed loop. Keys, defaults and units: ManipExecuteJobConfig in contactplan/jobs/manip_execute.py
# (`--cfg job` prints them).
defaults:
  - /schema/job@_here_: manip_execute
  - _self_
name: manip_execute
