# Two fingers and a cube on a plane (paper sec. 5, SPEC.md "Manipulation"). Units: m, kg, s.
name: cube
size: [0.1, 0.1, 0.1]
mass: 0.5
mu: 0.8              # finger-object friction
mu_env: 0.8          # object-ground friction (the reference code used 0.5)
gravity: 9.81
surface_margin: 0.8  # an 8 cm square contact surface on each 10 cm face
dt: 0.1
contact_duration: 1  # d: steps each mode lasts
horizon: null        # optional check: T = n_primitives * (static_modes + moving_modes) * d
primitives: [S]
static_modes: 3
moving_modes: 7
primitive_ranges:    # uniform ranges of each primitive's parameters (relative to the current pose)
  S: {dy: [-0.10, 0.10]}
  SC: {dx: [-0.05, 0.05], dy: [-0.05, 0.05], yaw_deg: [-45.0, 45.0]}
  R: {yaw_deg: [-90.0, 90.0]}
  L: {dz: [0.0, 0.10]}
  P: {pitch_deg: [0.0, 45.0]}
initial_xy_range: 0.05
initial_yaw_range_deg: 90.0
xy_bound: 0.08
reward_scale: 0.5    # N: partial credit exp(-residual / scale) per step of an infeasible plan
reward: residual     # residual | integration (the reference code's roll-forward reward)
