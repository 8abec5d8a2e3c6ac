# @package _global_
# Paper sec. 4.1.2: the time of one policy call (batch 1, one torch thread; p50 / p95, eager and TorchScript)
# for 15, 5 and 2 DDIM steps, and the success at each step count on 10 unseen goals that MCTS solves.
#   python -m contactplan +experiment=stones_policy_latency [job.sampling_steps=[15,5,2]]
defaults:
  - /simulator: pybullet
  - /checker: physics
  - override /job: stones_policy
  - override /problem: stepping_stones
  - override /robot: solo12
  - override /method: stones_mcts
  - _self_
name: stones_policy_latency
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
  experiment: policy_latency
  policies:  # beside the default Diffusion (checkpoints/stones_unet1d_multigoal.pt, the paper's U-Net)
    # not the paper's: nearest-stone offsets as U-Net input, stone dropout (stones_train_diffusion_local_multigoal)
    Diffusion-local: checkpoints/stones_unet1d_local_multigoal.pt
