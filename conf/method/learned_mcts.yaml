# MCTS with the learned guide (paper sec. 3.2): PUCT selection (c = 0.5) on the policy-value network's
# priors, leaf value max(network value, rollout), rollouts drawn from the network's priors, the feasibility
# classifier gating priors and value; each complete plan checked by the object ADMM. By default the guide
# shipped in checkpoints/ (trained on tasks of at most two primitives; remake it: make guide); another one:
#   python -m contactplan method=learned_mcts method.model.policy_value_checkpoint=<run>/checkpoints/policy_value.pt
#     method.model.feasibility_checkpoint=<run>/checkpoints/feasibility.pt   (or =null: no gate)
defaults:
  - /schema@_here_: method
  - /searcher@searcher: mcts
  - /solver@solver: object_admm
  - /model@model: cube_guide
  - _self_
label: MCTS (learned)
searcher:
  selection: puct
  exploration: 0.5
  rollout_policy: model
model:
  policy_value_checkpoint: checkpoints/cube_policy_value.pt
  feasibility_checkpoint: checkpoints/cube_feasibility.pt
