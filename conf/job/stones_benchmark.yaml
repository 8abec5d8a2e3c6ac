# `trials` seeded maps per setting; a setting is a set of problem overrides.
# Keys, defaults and units: StonesBenchmarkJobConfig in contactplan/jobs/stones_benchmark.py (`--cfg job` prints them).
defaults:
  - /schema/job@_here_: stones_benchmark
  - _self_
name: stones_benchmark
