# Offline check: the centroidal ADMM on the whole plan at once, no physics (contactplan/checkers/centroidal.py;
# its parameters, defaults and units: CentroidalCheckConfig there).
defaults:
  - /schema/checker@_here_: centroidal
  - /gait@gait: jump
  - _self_
name: centroidal
