# two_link_circle.yaml with beta set from beta_0 as the arm moves (beta_auto, margin 2: beta =
# 3 beta_0, at least 1), against the hand-picked beta = 15 of two_link_circle.yaml: the tip within
# 1.9 um of the circle after 10 s, against 3.9 um by hand; the kept energy is the same (docs/curves.md).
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
    beta: 15.0          # the first sample's; then beta_auto's
    beta_auto:
      enabled: true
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
