# A trained locomotion policy instead of a search: before every jump it picks the next two stances, executed
# in physics as it goes (searchers/policy.py); only for problem=stepping_stones with checker=physics.
# Its parameters, defaults and units are PolicySearchConfig there; the methods stones_{mlp,pointer_net,
# diffusion} name their checkpoints.
defaults:
  - /schema/searcher/policy@_here_
  - _self_
name: policy
