# Solo12 from example-robot-data (contactplan/robots/solo12.py); the URDF weighs 2.50 kg.
# Parameters, defaults and units: Solo12Config there (`--cfg job` prints them).
defaults:
  - /schema/robot@_here_: solo12
  - _self_
name: solo12
