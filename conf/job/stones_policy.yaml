# The locomotion learning experiments (paper sec. 4.1) with trained policies (job.policies: label -> checkpoint):
#   python -m contactplan +experiment=stones_multimod | stones_static_env | stones_dynamic_env | stones_policy_latency
# Keys, defaults and units: StonesPolicyJobConfig in contactplan/jobs/stones_policy.py (`--cfg job` prints them).
defaults:
  - /schema/job@_here_: stones_policy
  - _self_
name: stones_policy
