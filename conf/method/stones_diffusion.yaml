# The diffusion policy (U-Net1D, DDIM) trained on the multigoal demonstrations, in place of the search: before
# every jump it picks the next two stances (searchers/policy.py), e.g.
#   python -m contactplan +experiment=stones_benchmark method=stones_diffusion
defaults:
  - /schema@_here_: method
  - /searcher@searcher: policy
  - /solver@solver: centroidal_admm
  - _self_
label: Diffusion policy
searcher:
  checkpoint: checkpoints/stones_unet1d_multigoal.pt
