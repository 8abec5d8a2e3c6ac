# @package _global_
# Paper sec. 4.1.2, static environments: the diffusion policy trained on multigoal, on goals of 20 unseen maps
# (12 stones removed, alpha = 0) that MCTS solves; replays of training goals (the share of new plans); one
# corner goal replayed 20 times (successes, distinct plans); the projection error.
#   python -m contactplan +experiment=stones_static_env [job.n_maps=20]
defaults:
  - /simulator: pybullet
  - /checker: physics
  - override /job: stones_policy
  - override /problem: stepping_stones
  - override /robot: solo12
  - override /method: stones_mcts
  - _self_
name: stones_static_env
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
  experiment: static_env
  policies:  # beside the default Diffusion (checkpoints/stones_unet1d_multigoal.pt, the paper's U-Net)
    # not the paper's: nearest-stone offsets as U-Net input, stone dropout (stones_train_diffusion_local_multigoal)
    Diffusion-local: checkpoints/stones_unet1d_local_multigoal.pt
