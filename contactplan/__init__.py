"""contactplan: long-horizon contact planning with MCTS and biconvex ADMM."""

__version__ = "0.1.0"
