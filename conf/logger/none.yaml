# No experiment tracking: metrics go to metrics.json in the run directory only.
name: none
