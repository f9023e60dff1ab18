# A Panda (fingers locked, gravity on) pulled by a joint-space potential whose minimum q* lies
# 0.47 rad beyond joint 4's upper limit (-0.0698 rad): without a barrier the arm runs into the
# stop. limits.margin raises U_b = k delta^3 / (6 m) within 0.3 rad of each limit, stiffness
# k = 250 N m/rad at joint 4's limit: 3.75 J there, more than the 3.32 J the field can spend
# between the start and that limit, so joint 4 never reaches it, whatever the damping (the wrists'
# k is lowered to 40 N m/rad, so that the barrier's force fits half their 12 N m). The damping
# (d = 2/s) lets the arm settle, joint 4 inside its margin; U_k + U (U_b included) never rises.
robot_sim:
  ros__parameters:
    rate_hz: 1000.0
    mode: lockstep
    duration: 6.0
    model:
      urdf: package://example-robot-data/robots/panda_description/urdf/panda.urdf
      locked_joints: [panda_finger_joint1, panda_finger_joint2]
      gravity: true
    initial:
      q: [0.0, -0.3, 0.0, -2.2, 0.0, 2.0, 0.8]
      qdot: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
passive_controller:
  ros__parameters:
    beta: 2.0
    model:
      urdf: package://example-robot-data/robots/panda_description/urdf/panda.urdf
      locked_joints: [panda_finger_joint1, panda_finger_joint2]
      gravity: true
    field:
      type: potential
    potential:
      space: joint
      q_star: [0.0, -0.3, 0.0, 0.4, 0.0, 2.0, 0.8]
      mu: 1.0
    limits:
      margin: 0.3                      # [rad]
      stiffness: 250.0                 # [N m/rad] at the limit: 3.75 J
    damping:
      gain: 2.0                        # [1/s]
      space: joint
