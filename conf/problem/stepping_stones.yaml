# Solo12 on stepping stones (paper sec. 4.1, SPEC "Locomotion"; contactplan/problems/stepping_stones/).
# World frame, x front, y left, z up; m. Parameters, defaults and units: SteppingStonesConfig in problem.py
# (the terrain's are TerrainParams in terrain.py); e.g. problem.alpha_xy=0.5 problem.n_removed=12.
# Search: problem.reward=graph (goal distance along the stones, the default) | euclidean (eq. 2);
# problem.gate=enforce (centroidal ADMM + leg reach before the checker, the default) | audit | off.
# The paper's search: problem.reward=euclidean problem.prune_unreachable=false problem.gate=off.
defaults:
  - /schema/problem@_here_: stepping_stones
  - _self_
name: stepping_stones
