# MIQP baseline, Aceituno-Cabezas & Rodriguez RSS 2020 (solvers/miqp.py). Plans contacts with searcher direct
# (conf/method/miqp.yaml); with another searcher it checks one fixed contact sequence (binaries fixed).
# Its parameters, defaults and units are MIQPConfig there; `python -m contactplan --cfg job` prints them.
defaults:
  - /schema/solver/miqp@_here_
  - _self_
name: miqp
