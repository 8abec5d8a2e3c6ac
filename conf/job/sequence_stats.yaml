# The solver on `sequences` random legal contact sequences of `trials` tasks per group: feasible fraction,
# iterations and time. Example: python -m contactplan job=sequence_stats trials=5
# Keys, defaults and units: SequenceStatsJobConfig in contactplan/jobs/sequence_stats.py (`--cfg job` prints them).
defaults:
  - /schema/job@_here_: sequence_stats
  - _self_
name: sequence_stats
