# `trials` seeded maps per setting; a setting is a set of problem overrides.
name: stones_benchmark
settings:
  alpha0: {alpha_xy: 0.0, alpha_h: 0.0}
  randomised: {alpha_xy: 0.5, alpha_h: 0.2}
