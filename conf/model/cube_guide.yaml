# The learned guide of the cube search (models/cube_guide.py; paper sec. 3.2): the trained policy-value
# network's priors and value, gated by the feasibility classifier (P(feasible) < 0.5: uniform prior, value 0).
# Not a network itself: its checkpoints come from job=train (CubeGuideConfig there). Used by method=learned_mcts:
#   method=learned_mcts method.model.policy_value_checkpoint=<run>/checkpoints/policy_value.pt
#     method.model.feasibility_checkpoint=<run>/checkpoints/feasibility.pt
defaults:
  - /schema/model/cube_guide@_here_
  - _self_
name: cube_guide
