# Two FingerPro fingers facing each other across the cube workspace (contactplan/robots/two_fingers.py).
# Parameters, defaults and units: TwoFingersConfig there; e.g. robot.ik_tolerance=0.01.
defaults:
  - /schema/robot@_here_: two_fingers
  - _self_
name: two_fingers
