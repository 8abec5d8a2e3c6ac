"""Learning from MCTS search data: sharded datasets, data modules and training objectives."""
