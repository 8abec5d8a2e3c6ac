# Solo12 on stepping stones (paper sec. 4.1, SPEC.md "Locomotion"). World frame, x front, y left, z up; m.
name: stepping_stones
# Terrain (SPEC.md "Terrain"): a grid of cylinders centred on the origin, id = i_x * n_y + i_y.
grid: [9, 9]                # stones along x, y
spacing: [0.19, 0.147]      # (e_x, e_y) grid spacing
radius: 0.044               # stone top radius, < min(spacing) / 2
height: 0.10                # nominal stone height h
alpha_xy: 0.0               # centre shift U(-a, a) * (spacing / 2 - radius) per axis, a in [0, 1]
alpha_h: 0.0                # height h * (1 + U(-a_h, a_h)), a_h in [0, 1)
n_removed: 9                # stones removed per map (never the start stones)
goal_distance: [0.28, 0.42] # start centre to goal centre (xy), [d_min, d_max]
goal_tolerance: 0.07        # each goal stone within this of the translated nominal stance
# Search (SPEC.md "Search").
foot_ellipse_scale: 1.1     # per-foot reach: ellipse (e_x, e_y) * (scale + alpha_xy / 2) about its stone
d_step: 0.25                # the 4-foot centre moves inside the ellipse (d_step, ratio * d_step)
centre_ellipse_ratio: 0.65
stance_tolerance: 0.12      # m, each foot within this of its nominal place about the stance centre (null: off)
keep_fraction: 0.3333333333333333  # the best third by goal distance (rounded up, at least 1)
max_jumps: 12               # horizon: searched jumps after which a state not at the goal scores -W unchecked
start_repeats: 2            # the checked plan opens with the start stance this many times
reward_weight: 1.0          # W
terminal_reward: binary     # binary (+-W from the dynamic check) | shaped (W * sigma(checker score) if infeasible)
