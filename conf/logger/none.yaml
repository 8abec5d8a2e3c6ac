# No experiment tracking: metrics go to metrics.json in the run directory only.
defaults:
  - /schema/logger@_here_: none
  - _self_
name: none
