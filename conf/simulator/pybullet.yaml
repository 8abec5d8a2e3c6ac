# PyBullet in DIRECT mode (contactplan/simulators/pybullet_sim.py): torque-controlled Solo12, sphere feet.
name: pybullet
dt: 1.0e-3              # s, 1 kHz
friction: 0.8           # Coulomb coefficient of every contact
restitution: 0.0        # inelastic contacts
solver_iterations: 50   # constraint-solver iterations per step
contact_erp: 0.2        # error reduction of contact constraints
