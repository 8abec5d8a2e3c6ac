# MCTS with the learned guide (paper sec. 3.2): PUCT selection (c = 0.5) on the policy-value network's
# priors, leaf value max(network value, rollout), the feasibility classifier gating both; each complete plan
# checked by the object ADMM. The checkpoints are required (train them: +experiment=manip_train_policy_value):
#   python -m contactplan method=learned_mcts method.model.policy_value_checkpoint=<run>/checkpoints/policy_value.pt
#     method.model.feasibility_checkpoint=<run>/checkpoints/feasibility.pt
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
