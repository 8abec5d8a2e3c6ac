# Two fingers and a cube on a plane (paper sec. 5, SPEC "Manipulation"; contactplan/problems/cube/problem.py).
# Parameters, defaults and units: CubeProblemConfig there; e.g. problem.primitives=[SC,SC] problem.mu_env=0.5.
defaults:
  - /schema/problem@_here_: cube
  - _self_
name: cube
