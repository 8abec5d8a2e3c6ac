# Two FingerPro fingers and the cube in MuJoCo (contactplan/simulators/mujoco_fingers.py), 1 kHz, headless.
# Parameters, defaults and units: MuJoCoFingersConfig there (`--cfg job` prints them).
defaults:
  - /schema/simulator@_here_: mujoco_fingers
  - _self_
name: mujoco_fingers
