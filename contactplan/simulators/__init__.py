"""Physics simulators that execute Solo12 plans: PyBullet and MuJoCo behind one interface."""
