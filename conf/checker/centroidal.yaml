# Offline check: the centroidal ADMM on the whole plan at once, no physics (checkers/).
defaults:
  - /gait@gait: jump
  - _self_
name: centroidal
mass: 2.5                # kg, used only when no robot is built
