# No tree: the solver chooses the contacts itself (pair with solver=miqp).
name: direct
time_limit_s: null     # s, model building and solving together; null: the solver's own time_limit_s
