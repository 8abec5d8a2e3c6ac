# Biconvex ADMM over contact locations and forces (solvers/object_admm.py). Its parameters, defaults and
# units are ObjectADMMConfig there; `python -m contactplan --cfg job` prints them; override any: solver.rho=2.
defaults:
  - /schema/solver/object_admm@_here_
  - _self_
name: object_admm
