# MuJoCo through MjSpec (contactplan/simulators/mujoco_sim.py): free joint, 12 motors, floor and stones.
# Parameters, defaults and units: MuJoCoConfig there (`--cfg job` prints them).
defaults:
  - /schema/simulator@_here_: mujoco
  - _self_
name: mujoco
