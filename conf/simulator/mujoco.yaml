# MuJoCo through MjSpec (contactplan/simulators/mujoco_sim.py): free joint, 12 motors, floor and stones.
name: mujoco
dt: 1.0e-3                # s, 1 kHz
friction: 0.8             # sliding friction of every contact
solref: [0.005, 1.0]      # contact time constant (s, >= 2 dt) and damping ratio
integrator: implicitfast  # euler | implicitfast | implicit | rk4
cone: elliptic            # pyramidal | elliptic
