# The MIQP baseline (Aceituno-Cabezas & Rodriguez): the solver chooses the contacts itself (searcher direct).
#   python -m contactplan method=miqp
defaults:
  - /schema@_here_: method
  - /searcher@searcher: direct
  - /solver@solver: miqp
  - _self_
label: MIQP
