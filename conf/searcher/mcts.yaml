# MCTS^U by default: uniform prior, value 0 (no model).
name: mcts
budget: 100            # distinct complete plans checked by the solver
time_limit_s: 60.0
selection: ucb         # ucb (eq. 1) | puct
exploration: 0.5
rollout_depth: null    # null: roll out to a complete plan; k: k random actions then the shaped reward
unvisited: random      # random | greedy (highest shaped reward first)
backup: mean           # mean (eq. 1) | max: a child scores the max over its children, recursively
max_iterations: 100000
