# Paper Fig. 7: oscillation along an integral curve of w = g^-1 dU in a potential with its minimum at the
# tip position (0, 1), elbow q2 > 0 (q* = [pi/6, 2 pi/3]); Hessian = mu g at q* (Section V), mu = 1.
# tau = tau_a - dU (eq. 14). beta_0 -> inf at the minimum (|w| -> 0), so Theorem 3's monotone 1/2<p,p>
# only holds where beta > beta_0.
robot_sim:
  ros__parameters:
    rate_hz: 1000.0
    mode: lockstep
    duration: 20.0
    initial:
      q: [0.034321619544536386, 1.0121957614520958]     # tip at (1.5, 0.9)
      qdot: [0.04689595420670214, 0.45674046827796966]
passive_controller:
  ros__parameters:
    beta: 2.0
    field:
      type: potential
    potential:
      target: [0.0, 1.0]
      mu: 1.0
pvfc_controller:  # the baseline of `compare` (Li-Horowitz PVFC): E_bar > max 1/2 V'M(q)V = 13.8 J over the joint grid
  ros__parameters:
    E_bar: 15.0
    gamma: 1.0
    flywheel_inertia: 0.1
passive_ds_controller:  # the third controller of `compare`: f = -(x - target), damped to it
  ros__parameters:
    ds.target_gain: 1.0 # [1/s]
    ds.lambda1: 20.0    # [N s/m]
    ds.lambda2: 20.0
