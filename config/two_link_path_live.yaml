# Your own path, live: the two-link circle (two_link_circle.yaml) until t = 8 s, when run_scenario
# publishes a nav_msgs/Path on passive_controller/path (the live_path section: 10 waypoints of a
# "peanut" round the same centre, its first pose repeated last: a closed path). The controller
# takes it as its parameters (field.type task_curve, curve.shape path, curve.points ...) at the
# next sample and the tip turns onto it; the law stays workless through the switch. By hand, on a
# running system:
#   ros2 topic pub --once /passive_controller/path nav_msgs/msg/Path \
#     "{header: {frame_id: base_link}, poses: [{pose: {position: {x: 0.48, y: 1.2}}}, ...]}"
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
pvfc_controller:  # the baseline of `compare`: E_bar above max 1/2 w'M(q)w on the joint grid
  ros__parameters:
    E_bar: 200.0
analysis:  # what the metrics and figures measure (not a node: run_scenario and plot_run read it)
  ros__parameters:
    settle: 14.0      # tracking metrics over t >= settle [s]: 6 s after the switch
live_path:  # not a node: run_scenario publishes it on passive_controller/path at `at`
  ros__parameters:
    at: 8.0
    points: [0.4800, 1.2000, 0.0000,
           0.3436, 1.4496, 0.0000,
           0.1036, 1.5189, 0.0000,
           -0.1036, 1.5189, 0.0000,
           -0.3436, 1.4496, 0.0000,
           -0.4800, 1.2000, 0.0000,
           -0.3436, 0.9504, 0.0000,
           -0.1036, 0.8811, 0.0000,
           0.1036, 0.8811, 0.0000,
           0.3436, 0.9504, 0.0000,
           0.4800, 1.2000, 0.0000]
