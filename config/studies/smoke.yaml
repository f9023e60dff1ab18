# A first study (seconds): Fig. 6 for 1 s, the energy mode against plain hold over command_delay.
#   study config/studies/smoke.yaml
study:
  scenario: fig6_lines.yaml
  duration: 1.0
  sweep:
    robot_sim.command_delay: [0, 1, 2, 3]
    passive_controller.energy_correction.enabled: [true, false]
  metrics: [kinetic_drift, max_abs_torque]
  figures:
    - {x: robot_sim.command_delay, y: passive_controller.energy_correction.enabled,
       metric: kinetic_drift, threshold: 1.0e-4}
