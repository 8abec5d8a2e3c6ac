# The paper's dynamic check: execute the plan on Solo12 in the simulator (checkers/ PhysicsCheck):
# jump-gait MPC on the centroidal ADMM (the `solver` group), whole-body control, 1 kHz.
defaults:
  - /gait@gait: jump
  - _self_
name: physics
controller:              # WholeBodyController parameters (controllers/whole_body.py)
  kp_stance: 6.0         # N.m/rad, joint PD of stance legs
  kd_stance: 0.15        # N.m.s/rad
  kp_swing: 4.0          # N.m/rad, joint PD of swing legs
  kd_swing: 0.08         # N.m.s/rad
  swing_world: true      # swing feet track world targets from the measured base pose
replan_period: 0.05      # s between MPC solves
success_checks: 15       # consecutive checks on the goal stones that make a success
check_period: 0.025      # s between checks
stone_margin: 0.01       # m beyond the stone radius that still counts as on the stone
min_base_height: 0.08    # m above the lowest foothold under which the robot has fallen
extra_time: 0.5          # s after the last landing and the checks before a timeout
leg_drop: 0.22           # m, the largest CoM height above a swing foot's target (the legs' reach)
half_knot_lead: true     # the MPC's x0 / CoM reference read half a knot ahead (semi-implicit model positions)
acceleration_feedforward: true  # the CoM acceleration of the planned forces enters the WBC's inverse dynamics
landing_blend: 0.05       # s from the touch-down base orientation to level
