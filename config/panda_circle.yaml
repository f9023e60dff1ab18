# A Panda (example-robot-data; fingers locked, gravity on in plant and controller) laps a horizontal
# circle with its hand frame: c = (0.45, 0, 0.45) m, r = 0.1 m, k = 5 / m. 7 joints for a 3-D task:
# the posture term -k_n N (q - q_rest) in the null space (J w = v still) keeps the self-motion away
# from the joint limits. Started 30 mm outside the circle, moving along w. Per-joint torque limits
# are the URDF's (87 N m for joints 1-4, 12 N m for 5-7).
robot_sim:
  ros__parameters:
    rate_hz: 1000.0
    mode: lockstep
    duration: 20.0
    model:
      urdf: package://example-robot-data/robots/panda_description/urdf/panda.urdf
      locked_joints: [panda_finger_joint1, panda_finger_joint2]
      gravity: true
    initial:
      q: [0.0, -0.1375730019, 0.0, -2.01173042086, 0.0, 2.19874185692, 0.8]
      qdot: [0.21356757864, -0.156192901957, 0.068675429474, -0.113396622313, 2.830297186931, -0.19384458541, -1.489307777729]
passive_controller:
  ros__parameters:
    beta: 10.0
    model:
      urdf: package://example-robot-data/robots/panda_description/urdf/panda.urdf
      locked_joints: [panda_finger_joint1, panda_finger_joint2]
      gravity: true
    field:
      type: task_curve
    curve:
      shape: circle
      center: [0.45, 0.0, 0.45]
      radius: 0.1
      normal: [0.0, 0.0, 1.0]
      gain: 5.0
      posture_gain: 1.0
      q_rest: [0.0, -0.3, 0.0, -2.2, 0.0, 2.0, 0.8]
    # The joint-limit barrier (docs/curves.md). In lockstep the arm stays >= 0.78 rad from every
    # limit, so the barrier is never active there (U_b = 0, the same numbers). The self-motion
    # is sensitive, though: in real time, with late commands, it can take joints 5 and 6 to their
    # stops (measured: 0.15 J lost into a stop in 12 s). The barrier holds them off passively.
    limits:
      margin: 0.3
      stiffness: 100.0
passive_ds_controller:  # `run_scenario --controller passive_ds_controller`: the same circle
  ros__parameters:
    ds.lambda1: 200.0          # [N s/m]
    ds.lambda2: 200.0
    ds.speed: 0.5              # [m/s]: ours' tip speed at the start
    ds.null_damping: 1.0       # [N m s/rad]
    ds.posture_stiffness: 20.0 # [N m/rad] towards curve.q_rest: without it the self-motion hits joints 2 and 4

analysis:
  ros__parameters:
    settle: 10.0
