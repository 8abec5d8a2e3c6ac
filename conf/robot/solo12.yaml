# Solo12 from example-robot-data (contactplan/robots/solo12.py); the URDF weighs 2.50 kg.
name: solo12
torque_limit: 10.0            # N.m per joint (the URDF's 1000 N.m are placeholders)
joint_velocity_limit: 30.0    # rad/s, checked by controllers
foot_radius: null             # m; null reads it from the foot collision geometry (0.016 m)
standing_state: standing      # SRDF group_state: standing (HAA +-0.1 rad) or straight_standing
ik_tolerance: 1.0e-5          # m, foot IK stops below this error
ik_max_iters: 30              # damped Newton iterations per IK call
ik_damping: 1.0e-6            # m^2, Levenberg-Marquardt damping
