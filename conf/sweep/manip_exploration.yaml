# @package _global_
# Ablation of the MCTS exploration constant on the Table 1 protocol, across seeds:
#   python -m contactplan +experiment=manip_primitives +sweep=manip_exploration trials=10
hydra:
  mode: MULTIRUN
  sweeper:
    params:
      method.searcher.exploration: 0.1,0.5,2.0
      seed: 0,1
