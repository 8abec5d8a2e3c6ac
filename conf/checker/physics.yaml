# The paper's dynamic check: execute the plan on Solo12 in the simulator (controllers/checks.py PhysicsCheck):
# jump-gait MPC on the centroidal ADMM (the `solver` group), whole-body control, 1 kHz.
defaults:
  - /gait@gait: jump
  - _self_
name: physics
controller: {}           # WholeBodyController gains (controllers/whole_body.py); {} = its defaults
replan_period: 0.05      # s between MPC solves
success_checks: 15       # consecutive checks on the goal stones that make a success
check_period: 0.025      # s between checks
stone_margin: 0.01       # m beyond the stone radius that still counts as on the stone
min_base_height: 0.08    # m above the lowest foothold under which the robot has fallen
extra_time: 0.5          # s after the last landing and the checks before a timeout
leg_drop: 0.22           # m, the largest CoM height above a swing foot's target (the legs' reach)
