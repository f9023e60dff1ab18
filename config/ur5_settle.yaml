# ur5_target.yaml, settling: the same UR5, start and target, with damping after the law.
# tau_d = -d g qdot (damping.space joint) takes the energy the paper's law keeps: U_k + U falls
# at every sample and the tool comes to rest at the target instead of swinging through it.
# mu = 1 (a task-space frequency of 1 rad/s at q*) and d = 1.5 settle the redundant arm fastest:
# the arm comes to rest on the self-motion manifold away from q*, where the target direction is
# softer (its slowest mode decays as if mu were ~0.5; d = 2 sqrt(mu) = 2 over-damps it).
# Measured offline and through the ROS loop: 0.16 mm and U_k = 4e-8 J at 10 s.
robot_sim:
  ros__parameters:
    rate_hz: 1000.0
    mode: lockstep
    duration: 12.0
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
      mu: 1.0                          # peak |tau| 44 N m (shoulder, gravity), wrists < 1 N m
    damping:
      gain: 1.5                        # [1/s]
      space: joint
analysis:  # what the metrics measure (not a node: run_scenario and plot_run read it from the run)
  ros__parameters:
    settle_distance: 0.001             # [m] the tool within 1 mm of the target ...
    settle_kinetic: 1.0e-6             # [J] ... and U_k below this: settled
pvfc_controller:
  ros__parameters:
    E_bar: 50.0
