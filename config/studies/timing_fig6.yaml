# Where does the energy promise hold under a real loop's timing? Fig. 6 (20 s, the push at 10 s),
# the energy mode against plain hold, over the rate and robot_sim's lockstep timing (the same
# channel as in real time: a command `command_delay` samples late; at each tick the newest one late
# with probability `late_probability`, in bursts of `late_burst`). 432 runs, ~10 min on 2 cores.
#   study config/studies/timing_fig6.yaml
study:
  scenario: fig6_lines.yaml
  duration: 20.0
  sweep:
    robot_sim.rate_hz: [100.0, 300.0, 1000.0, 3000.0]
    robot_sim.command_delay: [0, 1, 2, 3, 4, 5]
    robot_sim.late_probability: [0.0, 0.1, 0.3]
    robot_sim.late_burst: [1, 5, 20]
    passive_controller.energy_correction.enabled: [true, false]
  metrics: [deviation_before_push, deviation_after_push, final_misalignment_deg, max_abs_torque]
  figures:
    - {x: robot_sim.command_delay, y: robot_sim.rate_hz, metric: deviation_before_push,
       threshold: 1.0e-4, title: 'energy mode, on time otherwise: max |E - E0| / E0 before the push',
       where: {passive_controller.energy_correction.enabled: true, robot_sim.late_probability: 0.0,
               robot_sim.late_burst: 1}}
    - {x: robot_sim.command_delay, y: robot_sim.rate_hz, metric: deviation_before_push,
       threshold: 1.0e-4, title: 'plain hold, on time otherwise: max |E - E0| / E0 before the push',
       where: {passive_controller.energy_correction.enabled: false, robot_sim.late_probability: 0.0,
               robot_sim.late_burst: 1}}
    - {x: robot_sim.late_burst, y: robot_sim.late_probability, metric: deviation_before_push,
       threshold: 1.0e-4, title: 'energy mode at 1 kHz, no delay: late commands in bursts',
       where: {passive_controller.energy_correction.enabled: true, robot_sim.rate_hz: 1000.0,
               robot_sim.command_delay: 0}}
