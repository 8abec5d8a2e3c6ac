# PyBullet in DIRECT mode (contactplan/simulators/pybullet_sim.py): torque-controlled Solo12, sphere feet.
# Parameters, defaults and units: PyBulletConfig there (`--cfg job` prints them).
defaults:
  - /schema/simulator@_here_: pybullet
  - _self_
name: pybullet
