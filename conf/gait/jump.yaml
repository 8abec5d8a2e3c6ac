# The jump gait of SPEC.md (controllers/gait.py JumpGait holds its parameters, defaults and units): all four
# feet land and take off together. Override e.g. checker.gait.com_height=0.27.
defaults:
  - /schema/gait@_here_: jump
  - _self_
