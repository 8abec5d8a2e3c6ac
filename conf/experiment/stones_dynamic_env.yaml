# @package _global_
# Paper sec. 4.1.2, dynamic environments: two stones of MCTS's plan removed before every jump while the diffusion
# policy walks to a diagonal goal; 5 unseen maps x 10 trials (the paper: 50 trials, 22 % success).
#   python -m contactplan +experiment=stones_dynamic_env [job.dynamic_maps=5 job.dynamic_trials=10]
defaults:
  - /simulator: pybullet
  - /checker: physics
  - override /job: stones_policy
  - override /problem: stepping_stones
  - override /robot: solo12
  - override /method: stones_mcts
  - _self_
name: stones_dynamic_env
# The shipped policies' gait and search: their demonstrations ran at a 0.23 m CoM height, before the
# planner's defaults moved to 0.25 m, a 0.31 m gate reach, the gate's fallback and pruned failures
# (README "Solo12 on stepping stones"); collections and policy experiments keep them, their data's.
checker:
  gait:
    com_height: 0.23
problem:
  n_removed: 12
  alpha_xy: 0.0
  alpha_h: 0.0
  gate_leg_reach: 0.30
  gate_fallback: null
  prune_failed: null
job:
  experiment: dynamic_env
  policies:  # beside the default Diffusion (checkpoints/stones_unet1d_multigoal.pt, the paper's U-Net)
    # not the paper's: nearest-stone offsets as U-Net input, stone dropout (stones_train_diffusion_local_multigoal)
    Diffusion-local: checkpoints/stones_unet1d_local_multigoal.pt
