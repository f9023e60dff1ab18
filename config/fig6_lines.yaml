# Paper Fig. 6: straight tip lines through the origin (constant w = [1, -2]), push on joint 2 at t = 10 s.
# The paper gives no numbers; these are ours. q1 absolute, q2 relative; SI units.
# beta = 1.5 > sup_q beta_0 = 1.21 for this w on this arm (Theorem 2 needs beta > beta_0).
robot_sim:
  ros__parameters:
    rate_hz: 1000.0
    mode: lockstep
    duration: 20.0
    initial:
      q: [-0.39082085365120567, 2.636232143305636]      # tip at (0.3, 0.4)
      qdot: [-0.26619171407038844, -1.9939784398750986]  # 0.5 w plus an equal part orthogonal to w: 45 deg off
    disturbance:
      start: [10.0]
      duration: [0.1]
      torque: [0.0, 2.0]
passive_controller:
  ros__parameters:
    beta: 1.5
    field:
      type: constant
      w: [1.0, -2.0]
pvfc_controller:  # the baseline of `compare` (Li-Horowitz PVFC): E_bar > max 1/2 w'M(q)w = 1.33 J
  ros__parameters:
    E_bar: 2.0
    gamma: 1.0
    flywheel_inertia: 0.1
analysis:  # what the metrics measure (not a node: run_scenario and plot_run read it from the run)
  ros__parameters:
    spread_windows: [5.0, 10.0, 18.0, 20.0]   # tip-direction spread over [5, 10] s and [18, 20] s
