# @package _global_
# Paper sec. 5.3: plans of the single primitives (T = 10, d = 1, MCTS^U, budget 100) executed with the eq. 3
# impedance controller in PyBullet and MuJoCo, open loop (the paper's) and closed loop.
#   python -m contactplan +experiment=manip_execute trials=10 [seed=1] [job.modes=[closed_loop]]
#   [~job.simulators.mujoco] (PyBullet only) [job.plan_files=[a.json,b.json]] (execute plan files)
defaults:
  - override /job: manip_execute
name: manip_execute
trials: 10
problem:
  contact_duration: 1
# The planner's reachability lets a non-tip link's capsule enter the cube by up to 3 cm (the reference code's
# bound, robot.collision_depth); such plans make the links hit the cube in physics (measured: most failures of
# `robot.collision_depth=0.03`). Plans for execution allow 1 cm; 0 loses plans (no reachable sequence).
# Measured (seed 0, trials=10, 2 shared CPU cores, 15.5 min): closed loop 90-100 % per primitive in both
# simulators; with collision_depth 0.03, 30-100 %, 56 of its 60 failures with a link on the cube.
robot:
  collision_depth: 0.01
job:
  tasks: [[S], [SC], [R], [L], [P]]
method:
  searcher:
    budget: 100
    time_limit_s: 60.0      # s, safety net
