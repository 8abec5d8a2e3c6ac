# MCTS^U by default: uniform prior, value 0 (no model) (searchers/mcts.py). Its parameters, defaults and
# units are MCTSConfig there; `python -m contactplan --cfg job` prints them; override any:
# method.searcher.budget=50.
defaults:
  - /schema/searcher/mcts@_here_
  - _self_
name: mcts
