# Biconvex ADMM over the centroidal states and foot forces of Solo12 (solvers/centroidal_admm.py). Its
# parameters, defaults and units are CentroidalADMMConfig there; `python -m contactplan --cfg job` prints them.
defaults:
  - /schema/solver/centroidal_admm@_here_
  - _self_
name: centroidal_admm
