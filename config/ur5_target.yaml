# A UR5 (example-robot-data) reaching a Cartesian point with a task-space potential: m = 3 < n = 6.
# U = 1/2 (x - x*)'K(x - x*) on the tool frame, K = mu (J g^-1 J')^-1 at a minimum (mu times the
# task-space inertia); gravity on in plant and controller (compensated). Started at rest 0.21 m away.
# The law keeps U_k + U: the tool swings through the target and back, as in Fig. 7.
robot_sim:
  ros__parameters:
    rate_hz: 1000.0
    mode: lockstep
    duration: 20.0
    model:
      urdf: package://example-robot-data/robots/ur_description/urdf/ur5_robot.urdf
      gravity: true
    initial:
      q: [0.0, -1.2, 1.5, -1.8, -1.57, 0.0]
      qdot: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
passive_controller:
  ros__parameters:
    beta: 2.0
    model:
      urdf: package://example-robot-data/robots/ur_description/urdf/ur5_robot.urdf
      gravity: true
    field:
      type: potential
    potential:
      space: task
      target: [0.7173, 0.2592, 0.1806]   # 0.21 m from the start's tool position
      mu: 0.5                          # |dU| at the start 17 N m, within the UR5 wrist limit (28 N m)
pvfc_controller:
  ros__parameters:
    E_bar: 50.0
