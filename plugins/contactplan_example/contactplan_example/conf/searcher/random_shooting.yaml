# Random-shooting baseline (plugin contactplan_example): random legal sequences, each distinct one checked
# once. Its parameters, defaults and units are RandomShootingConfig in contactplan_example/random_shooting.py.
defaults:
  - /schema/searcher/random_shooting@_here_
  - _self_
name: random_shooting
