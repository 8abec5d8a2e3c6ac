# MCTS^U: the tree search with no model (uniform prior, value 0), each complete plan checked by the
# object ADMM. A method is what a row of a results table compares (MethodConfig in contactplan/config.py).
#   python -m contactplan method.searcher.budget=50 method.solver.rho=2
defaults:
  - /schema@_here_: method
  - /searcher@searcher: mcts
  - /solver@solver: object_admm
  - _self_
label: MCTS^U
