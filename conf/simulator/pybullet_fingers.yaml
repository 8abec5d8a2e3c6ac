# Two FingerPro fingers and the cube in PyBullet (contactplan/simulators/pybullet_fingers.py), 1 kHz, headless.
# Parameters, defaults and units: PyBulletFingersConfig there (`--cfg job` prints them).
defaults:
  - /schema/simulator@_here_: pybullet_fingers
  - _self_
name: pybullet_fingers
