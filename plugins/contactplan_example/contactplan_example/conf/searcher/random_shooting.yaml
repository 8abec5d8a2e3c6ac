# Random-shooting baseline (plugin contactplan_example): random legal sequences, each distinct one checked once.
name: random_shooting
budget: 100         # most distinct complete sequences checked by the solver
time_limit_s: 60.0  # wall-clock limit of one search, checks included
max_draws: 10000    # most sequences drawn (repeats and dead ends count)
