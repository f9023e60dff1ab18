# The benchmark arm's tip laps a circle drawn in task space: c = (0, 1.2) m, r = 0.4 m, k = 3 / m,
# counter-clockwise (field.type task_curve; w = g^-1 J'(J g^-1 J')^-1 v(x), exact nabla_w w).
# The circle stays clear of the straight-arm singularity (|x| <= 1.6 m < 2 m). Started 186 mm
# outside it, moving along w. beta = 15: guiding fields turn fast (beta_0 reaches ~10 along the
# path; with beta = 2 the tip never settles and the elbow passes through the singularity).
robot_sim:
  ros__parameters:
    rate_hz: 1000.0
    mode: lockstep
    duration: 20.0
    initial:
      q: [0.04441863827237147, 2.032455318199363]      # tip at (0.514, 0.919): 186 mm outside
      qdot: [0.5621166538705967, -0.5847856325139501]   # 0.5 w
passive_controller:
  ros__parameters:
    beta: 15.0
    field:
      type: task_curve
    curve:
      shape: circle
      center: [0.0, 1.2]
      radius: 0.4
      gain: 3.0
      sense: 1
pvfc_controller:  # the baseline of `compare`: w grows without bound near the straight arm, so no
  ros__parameters:  # E_bar exceeds 1/2 w'M(q)w on the whole joint grid; 2 J does along this circle
    E_bar: 2.0
    E_bar_check: false
passive_ds_controller:  # the third controller of `compare` (Kronander-Billard passive DS)
  ros__parameters:
    ds.lambda1: 100.0   # [N s/m] along f
    ds.lambda2: 100.0   # [N s/m] across f
    ds.speed: 0.57      # [m/s]: f = 0.57 v(x), ours' tip speed at the start

analysis:  # what the metrics and figures measure (not a node: run_scenario and plot_run read it)
  ros__parameters:
    settle: 10.0      # tracking metrics over t >= settle [s]
