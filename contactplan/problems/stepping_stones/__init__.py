"""Solo12 on stepping stones: terrain generation, kinematic pruning, reward (eq. 2), start/goal sampling."""
