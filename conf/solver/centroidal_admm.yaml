# Biconvex ADMM over the centroidal states and foot forces of Solo12 (solvers/centroidal_admm.py).
name: centroidal_admm
rho: 50000.0                        # penalty on the dynamics residual (m, m/s, (L/m)/moment_scale in m/s)
max_iters: 100
tol: 0.001                          # dynamics violation for convergence (m/s, m, m^2/s)
weight_com: [1000.0, 1000.0, 10000.0]     # 1/m^2, CoM tracking per axis
weight_com_velocity: [10.0, 10.0, 10.0]   # s^2/m^2
weight_momentum: [100.0, 100.0, 100.0]    # s^2/m^4, on L/m (reference: zero)
terminal_factor: 10.0               # multiplier of the tracking weights on the last state
weight_force: 0.01                  # s^4/m^2, regularisation of each mass-normalised foot force
moment_scale: 0.25                  # m, lever arm that scales the momentum rows of the residual
fista_iters: 10                     # FISTA iterations at most per F-step (knots with active friction limits)
fista_tol: 0.001                    # m/s^2, FISTA stops when no mass-normalised force moves more
