# The paper's dynamic check: execute the plan on Solo12 in the simulator (contactplan/checkers/physics.py):
# jump-gait MPC on the centroidal ADMM (the method's solver), whole-body control, 1 kHz. Parameters,
# defaults and units: PhysicsCheckConfig there; e.g. checker.controller.kp_stance=8 checker.gait.com_height=0.27.
# Flights carry the angular momentum that lands them level (checker.flight_momentum=false: none); a run
# stops once its failure is certain (checker.stop_off_stone=false: only falls, strikes and low feet).
defaults:
  - /schema/checker@_here_: physics
  - /gait@gait: jump
  - _self_
name: physics
