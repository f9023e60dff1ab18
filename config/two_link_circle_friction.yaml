# The two-link circle (config/two_link_circle.yaml) on a plant with joint friction, and a speed
# that holds. Viscous damping 0.05 N m s/rad on both joints (plant.joint_damping): the paper's law
# is workless, so alone it lets the arm slow to rest along the circle (U_k 0.214 J -> 0.0074 J in
# 20 s). The speed regulator (speed.*) holds U_k at its start value, 0.2136 J: tau_s = lambda_s g
# qdot along the momentum, paid from a 2 J energy tank that it never overdraws (0.71 J used).
robot_sim:
  ros__parameters:
    rate_hz: 1000.0
    mode: lockstep
    duration: 20.0
    initial:
      q: [0.04441863827237147, 2.032455318199363]      # tip at (0.514, 0.919): 186 mm outside
      qdot: [0.5621166538705967, -0.5847856325139501]   # 0.5 w, U_k = 0.21357 J
    plant:
      type: rk4
      joint_damping: [0.05]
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
      quantity: kinetic
      target: 0.2135737   # [J]: the start's U_k
      gain: 50.0          # [1/s]: the friction's ~0.03 W leaves a steady 0.7 % below target
      tank: 2.0           # [J]
pvfc_controller:
  ros__parameters:
    E_bar: 200.0
analysis:
  ros__parameters:
    settle: 10.0
