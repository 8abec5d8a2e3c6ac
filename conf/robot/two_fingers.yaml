# Two FingerPro fingers facing each other across the cube workspace (contactplan/robots/two_fingers.py).
name: two_fingers
# World position (m) of each finger's finger_base_link (on its first joint's axis), and its yaw (deg).
# Finger 0 (yaw 0) works from +y, finger 1 (yaw 180) from -y.
base_positions:
  - [-0.03, 0.0, 0.32]
  - [0.03, 0.0, 0.32]
base_yaws_deg: [0.0, 180.0]
ik_tolerance: 0.02      # m, a surface centre counts as reached within this distance
ik_damping: 1.0e-3      # eps of J^T (J J^T + eps I)^-1
ik_max_iters: 100       # damped Newton iterations per IK attempt
collision_depth: 0.03   # m, deepest allowed penetration of a non-tip link into the object
