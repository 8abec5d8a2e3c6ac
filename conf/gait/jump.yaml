# The jump gait of SPEC.md (controllers/gait.py JumpGait): all four feet land and take off together.
period: 0.5              # s per jump (stance + flight)
stance_fraction: 0.4     # share of the period in stance
knot_dt: 0.05            # s between centroidal knots (10 per period)
com_height: 0.23         # m, nominal CoM height above the stance stones (SPEC: 0.27; this URDF stands with
                         # its CoM 0.21 m above the feet, and 0.23 measured best: README "Locomotion")
swing_height: 0.045      # m, foot apex above the higher of the two stones
mu: 0.8                  # friction coefficient of the planned forces (true Coulomb cone)
force_bounds: [0.15, 0.15, 0.3]  # per foot, times m g on F = f/m (see JumpGait.force_max)
horizon_stances: 2       # MPC horizon, in stances
