# No tree: the solver chooses the contacts itself (pair with solver miqp: conf/method/miqp.yaml)
# (searchers/direct.py). Its parameters, defaults and units are DirectSearchConfig there.
defaults:
  - /schema/searcher/direct@_here_
  - _self_
name: direct
