# No tree: the solver chooses the contacts itself (pair with solver=miqp).
name: direct
time_limit_s: 60.0     # s, model building and solving together
