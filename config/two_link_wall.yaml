# Contact (MuJoCo plant): the two-link tip laps the circle of config/two_link_circle.yaml, but a
# compliant wall (a box, face at y = 1.58 m, MuJoCo soft contact: time constant 0.05 s, damping
# ratio 1, friction 0.3) cuts off the circle's top. The tip (a 2 cm sphere) runs into it at a
# shallow angle, is pressed into it by the field while it slides along (the curve lies beyond the
# wall), and leaves where the circle comes back below the face. The contact takes most of the
# kinetic energy each lap; the speed regulator (speed.*) gives it back from a 5 J tank. The law
# adds no energy of its own: the arm's energy never exceeds its start plus the contact's and the
# tank's work (analysis: passivity_margin_min).
robot_sim:
  ros__parameters:
    rate_hz: 1000.0
    substeps: 10          # MuJoCo at 10 kHz: the contact force is resolved within a sample
    mode: lockstep
    duration: 20.0
    initial:
      q: [0.04441863827237147, 2.032455318199363]
      qdot: [0.5621166538705967, -0.5847856325139501]
    plant:
      type: mujoco
    environment:
      box_center: [0.0, 1.63, 0.0]   # [m]: face at y = 1.58
      box_size: [1.0, 0.05, 0.2]     # half sizes [m]
      timeconst: [0.05]
      dampratio: [1.0]
      friction: [0.3]
      tip_radius: 0.02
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
    speed:
      target: 0.2135737   # [J]: the start's U_k
      gain: 50.0
      tank: 5.0           # [J]
passive_ds_controller:  # the wall study's passive DS: f = 0.57 v(x), ours' speed at the start
  ros__parameters:
    ds.lambda1: 100.0
    ds.lambda2: 100.0
    ds.speed: 0.57

analysis:
  ros__parameters:
    settle: 10.0
