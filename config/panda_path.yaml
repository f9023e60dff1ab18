# A Panda (fingers locked, gravity on) follows your own path: a closed 3-D "peanut" through 12
# waypoints around (0.45, 0, 0.45) m, its radius 0.1 (1 + 0.2 cos 2 theta) m (concave at its waist)
# and its height 0.45 + 0.01 sin 3 theta m. curve.shape path joins the waypoints by a periodic C2
# cubic spline (fields/path.py); the field is the circle's, v = sigma t - k e, lifted to the joints
# as the circle is. beta_auto sets beta from beta_0 (up to 24 in the tight turns; beta = 10 by hand
# left the hand 0.14 mm off a tighter path of this kind). The start is panda_circle.yaml's
# (about 1 cm outside the path, moving). Offline: within 4.4 um of the path after 10 s, kinetic
# drift 3.1e-7.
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
    beta_auto:
      enabled: true
    model:
      urdf: package://example-robot-data/robots/panda_description/urdf/panda.urdf
      locked_joints: [panda_finger_joint1, panda_finger_joint2]
      gravity: true
    field:
      type: task_curve
    curve:
      shape: path
      dimension: 3
      closed: true
      points: [0.5700, 0.0000, 0.4500,
              0.5453, 0.0550, 0.4600,
              0.4950, 0.0779, 0.4500,
              0.4500, 0.0800, 0.4400,
              0.4050, 0.0779, 0.4500,
              0.3547, 0.0550, 0.4600,
              0.3300, 0.0000, 0.4500,
              0.3547, -0.0550, 0.4400,
              0.4050, -0.0779, 0.4500,
              0.4500, -0.0800, 0.4600,
              0.4950, -0.0779, 0.4500,
              0.5453, -0.0550, 0.4400]
      gain: 5.0
      posture_gain: 1.0
      q_rest: [0.0, -0.3, 0.0, -2.2, 0.0, 2.0, 0.8]
analysis:
  ros__parameters:
    settle: 10.0
