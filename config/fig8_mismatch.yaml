# Paper Fig. 8: Fig. 6 without the push, the controller's model wrong (rod masses 1.5 and 0.7 kg,
# inertias scaled with them, lengths true); the sim is the true arm. Remark 2: the true kinetic
# energy stays constant while tracking degrades.
robot_sim:
  ros__parameters:
    rate_hz: 1000.0
    mode: lockstep
    duration: 20.0
    initial:
      q: [-0.39082085365120567, 2.636232143305636]
      qdot: [-0.26619171407038844, -1.9939784398750986]
passive_controller:
  ros__parameters:
    beta: 1.5
    field:
      type: constant
      w: [1.0, -2.0]
    model:
      link_masses: [1.5, 0.7]
pvfc_controller:  # the baseline of `compare` (Li-Horowitz PVFC): E_bar > max 1/2 w'M(q)w = 1.07 J (own model)
  ros__parameters:
    E_bar: 2.0
    gamma: 1.0
    flywheel_inertia: 0.1
