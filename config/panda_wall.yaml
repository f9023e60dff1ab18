# Contact (MuJoCo plant) for a Panda: the hand laps the horizontal circle of
# config/panda_circle.yaml (c = (0.45, 0, 0.45) m, r = 0.1 m, gravity on in plant and controller),
# but a compliant wall (face at y = 0.08 m; MuJoCo soft contact: time constant 0.05 s, damping
# ratio 1, friction 0.3) cuts off the circle's +y side. The hand (a 2 cm sphere at panda_hand_tcp)
# runs into it, is pressed into it by the field while it slides along, and leaves. The speed
# regulator gives back from a 5 J tank what the contact takes; the law adds no energy of its own
# (analysis: energy_bound_margin_min_j, passivity_margin_min_j).
robot_sim:
  ros__parameters:
    rate_hz: 1000.0
    substeps: 10          # MuJoCo at 10 kHz: the contact force is resolved within a sample
    mode: lockstep
    duration: 20.0
    model:
      urdf: package://example-robot-data/robots/panda_description/urdf/panda.urdf
      locked_joints: [panda_finger_joint1, panda_finger_joint2]
      gravity: true
    plant:
      type: mujoco
    environment:
      box_center: [0.45, 0.13, 0.45]   # [m]: face at y = 0.08, across the circle's +y side
      box_size: [0.3, 0.05, 0.3]       # half sizes [m]
      timeconst: [0.05]
      dampratio: [1.0]
      friction: [0.3]
      tip_radius: 0.02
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
    speed:
      target: 0.1711934   # [J]: the start's U_k
      gain: 50.0
      tank: 5.0           # [J]
passive_ds_controller:  # the wall study's passive DS: panda_circle.yaml's
  ros__parameters:
    ds.lambda1: 200.0
    ds.lambda2: 200.0
    ds.speed: 0.5
    ds.null_damping: 1.0
    ds.posture_stiffness: 20.0
analysis:
  ros__parameters:
    settle: 10.0
