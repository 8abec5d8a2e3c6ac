# Random shooting (plugin contactplan_example): random legal complete sequences, each distinct one checked by
# the object ADMM; the baseline that a tree search has to beat. A method is what a row of a results table
# compares (MethodConfig in contactplan/config.py).
#   python -m contactplan method=random_shooting method.searcher.budget=50
defaults:
  - /schema@_here_: method
  - /searcher@searcher: random_shooting
  - /solver@solver: object_admm
  - _self_
label: random shooting
