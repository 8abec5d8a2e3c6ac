# The cube policy-value network (models/policy_value.py; paper sec. 3.2): an RNN over the chosen contact
# modes and an MLP over [pose, goal, progress] -> masked mode logits and a value in [-1, 1]. Its parameters,
# defaults and sizes are PolicyValueConfig there (CubeStateConfig in models/cube_state_config.py);
# select it as a method's model: +model@method.model=policy_value method.model.rnn_hidden=32
defaults:
  - /schema/model/policy_value@_here_
  - _self_
name: policy_value
