# Plan one task drawn from `seed` (or every task of `task_file`): plan files, a summary table, a plot.
name: plan
force_tol: 0.005     # N, mean force residual for a plan to count as feasible (plan format)
torque_tol: 0.0005   # N·m, mean torque residual
plot: true
objective: null
