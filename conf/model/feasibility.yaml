# The cube feasibility classifier (models/feasibility.py; paper sec. 3.2): the same state encoding as the
# policy-value network -> the logit that a contact sequence is dynamically feasible. Its parameters and
# defaults are FeasibilityConfig there (CubeStateConfig in models/cube_state_config.py).
defaults:
  - /schema/model/feasibility@_here_
  - _self_
name: feasibility
