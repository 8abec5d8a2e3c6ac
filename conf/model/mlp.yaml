# The MLP locomotion policy (models/mlp.py; paper App. B): all N = 81 stones (removed ones zeroed), the feet,
# the base velocity and the goal stones -> the stones of the next two stances; 35 736 parameters. Its
# parameters and defaults are MLPConfig there. Trained by +experiment=stones_train_mlp.
defaults:
  - /schema/model/mlp@_here_
  - _self_
name: mlp
