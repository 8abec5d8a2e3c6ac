# Biconvex ADMM over contact locations and forces (solvers/object_admm.py).
name: object_admm
rho: 1.0               # dynamics penalty
sigma: 1.0             # consensus penalty (forces <-> friction sets)
max_iters: 300
force_tol: 0.001       # N, worst step
torque_tol: 0.0001     # N·m, worst step
force_max: 10.0        # N, bound on each finger force norm
regularization: 0.001
location_prox: 0.001
torque_scale: 0.05     # m, weight of torque rows (1 / half edge)
check_every: 5
stall_checks: 6
stall_ratio: 0.95
