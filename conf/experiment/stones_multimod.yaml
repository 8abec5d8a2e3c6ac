# @package _global_
# Paper sec. 4.1.1, Fig. 3: MLP, Pointer-Net and diffusion trained on the multimod demonstrations, 20 seeded
# runs each from the start to the diagonal goal; which of the two demonstrated plans each run follows, the
# projection error, the base paths (multimod_paths.png) and the plan files.
#   python -m contactplan +experiment=stones_multimod [job.runs=20]
defaults:
  - /simulator: pybullet
  - /checker: physics
  - override /job: stones_policy
  - override /problem: stepping_stones
  - override /robot: solo12
  - override /method: stones_mcts
  - _self_
name: stones_multimod
# The shipped policies' gait and search: their demonstrations ran at a 0.23 m CoM height, before the
# planner's defaults moved to 0.25 m, a 0.31 m gate reach, the gate's fallback and pruned failures
# (README "Solo12 on stepping stones"); collections and policy experiments keep them, their data's.
checker:
  gait:
    com_height: 0.23
problem:
  n_removed: 0
  gate_leg_reach: 0.30
  gate_fallback: null
  prune_failed: null
job:
  experiment: multimod
  policies:
    MLP: checkpoints/stones_mlp_multimod.pt
    Pointer-Net: checkpoints/stones_pointer_net_multimod.pt
    Diffusion: checkpoints/stones_unet1d_multimod.pt
    # not the paper's: the U-Net also sees each noisy target's nearest stones (stones_train_diffusion_local)
    Diffusion-local: checkpoints/stones_unet1d_local_multimod.pt
