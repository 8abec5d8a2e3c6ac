# `trials` seeded tasks per group; a group is a list of concatenated primitives (S, SC, R, L, P).
# Keys, defaults and units: BenchmarkJobConfig in contactplan/jobs/benchmark.py (`--cfg job` prints them).
defaults:
  - /schema/job@_here_: benchmark
  - _self_
name: benchmark
