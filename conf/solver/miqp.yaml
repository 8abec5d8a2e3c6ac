# MIQP baseline, Aceituno-Cabezas & Rodriguez RSS 2020 (solvers/miqp.py). Plans contacts with searcher=direct;
# with another searcher it checks one fixed contact sequence (binaries fixed).
name: miqp
backend: scip            # scip (pyscipopt) | gurobi (needs gurobipy and a licence)
time_limit_s: 60.0       # s
big_m: 100.0             # force/location transforms, location on surface, complementarity, sticking
location_intervals: 4    # McCormick partition of each contact coordinate over [-half size, half size]
force_intervals: 2       # McCormick partition of each force coordinate over [-force_max, force_max]
force_max: 10.0          # N, bound on each finger force norm (inner bound: f_n <= force_max / sqrt(1 + mu^2))
newton_penalty: 10000.0  # weight of |sum f - f_des|^2 in the objective
cone_sides: 8            # friction pyramid inscribed in the Coulomb cone
first_feasible: true     # stop at the first solution (as the paper)
force_tol: 0.005         # N, worst step of the TRUE residuals for a feasible verdict
torque_tol: 0.0005       # N·m, worst step
env_force_max: 100.0     # N, bound on each ground force component
threads: 1
isolate: true            # solve in a forked child: a native SCIP crash is a failed trial, not a dead run
scip_params: {}          # extra SCIP parameters, e.g. {limits/gap: 0.01, misc/usesymmetry: 0}
verbose: false
