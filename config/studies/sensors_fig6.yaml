# sensor_study as a study: Fig. 6 before its push (10 s), the energy mode on, for each sensor
# (robot_sim sensor.*) and velocity source (passive_controller velocity.*) that suit each other,
# at 100 Hz and 1 kHz, through the ROS loop; each run measured from the plant's true states in
# its recording (studies.sensor_study.measure). `sensor_study` runs the same study; 62 runs.
study:
  scenario: fig6_lines.yaml
  loop: ros
  duration: 10.0
  sweep:
    robot_sim.rate_hz:
    - 100.0
    - 1000.0
  cases:
  - label: exact; velocity.source measured
    passive_controller.velocity.source: measured
  - label: exact; velocity.source difference
    passive_controller.velocity.source: difference
  - label: exact; velocity.source filter 50 Hz
    passive_controller.velocity.source: filter
    passive_controller.velocity.cutoff_hz: 50.0
  - label: exact; velocity.source observer 200 rad/s
    passive_controller.velocity.source: observer
    passive_controller.velocity.bandwidth: 200.0
  - label: exact; velocity.source observer 50 rad/s
    passive_controller.velocity.source: observer
    passive_controller.velocity.bandwidth: 50.0
  - label: 2^20 counts, position only; velocity.source difference
    robot_sim.sensor.encoder_counts: 1048576
    robot_sim.sensor.velocity: none
    passive_controller.velocity.source: difference
  - label: 2^20 counts, position only; velocity.source filter 50 Hz
    robot_sim.sensor.encoder_counts: 1048576
    robot_sim.sensor.velocity: none
    passive_controller.velocity.source: filter
    passive_controller.velocity.cutoff_hz: 50.0
  - label: 2^20 counts, position only; velocity.source observer 200 rad/s
    robot_sim.sensor.encoder_counts: 1048576
    robot_sim.sensor.velocity: none
    passive_controller.velocity.source: observer
    passive_controller.velocity.bandwidth: 200.0
  - label: 2^20 counts, position only; velocity.source observer 50 rad/s
    robot_sim.sensor.encoder_counts: 1048576
    robot_sim.sensor.velocity: none
    passive_controller.velocity.source: observer
    passive_controller.velocity.bandwidth: 50.0
  - label: 2^16 counts, position only; velocity.source difference
    robot_sim.sensor.encoder_counts: 65536
    robot_sim.sensor.velocity: none
    passive_controller.velocity.source: difference
    passive_controller.energy_correction.position_tolerance: 0.00019174759848570515
  - label: 2^16 counts, position only; velocity.source filter 50 Hz
    robot_sim.sensor.encoder_counts: 65536
    robot_sim.sensor.velocity: none
    passive_controller.velocity.source: filter
    passive_controller.velocity.cutoff_hz: 50.0
    passive_controller.energy_correction.position_tolerance: 0.00019174759848570515
  - label: 2^16 counts, position only; velocity.source observer 200 rad/s
    robot_sim.sensor.encoder_counts: 65536
    robot_sim.sensor.velocity: none
    passive_controller.velocity.source: observer
    passive_controller.velocity.bandwidth: 200.0
    passive_controller.energy_correction.position_tolerance: 0.00019174759848570515
  - label: 2^16 counts, position only; velocity.source observer 50 rad/s
    robot_sim.sensor.encoder_counts: 65536
    robot_sim.sensor.velocity: none
    passive_controller.velocity.source: observer
    passive_controller.velocity.bandwidth: 50.0
    passive_controller.energy_correction.position_tolerance: 0.00019174759848570515
  - label: 2^12 counts, position only; velocity.source difference
    robot_sim.sensor.encoder_counts: 4096
    robot_sim.sensor.velocity: none
    passive_controller.velocity.source: difference
    passive_controller.energy_correction.position_tolerance: 0.0030679615757712823
  - label: 2^12 counts, position only; velocity.source filter 50 Hz
    robot_sim.sensor.encoder_counts: 4096
    robot_sim.sensor.velocity: none
    passive_controller.velocity.source: filter
    passive_controller.velocity.cutoff_hz: 50.0
    passive_controller.energy_correction.position_tolerance: 0.0030679615757712823
  - label: 2^12 counts, position only; velocity.source observer 200 rad/s
    robot_sim.sensor.encoder_counts: 4096
    robot_sim.sensor.velocity: none
    passive_controller.velocity.source: observer
    passive_controller.velocity.bandwidth: 200.0
    passive_controller.energy_correction.position_tolerance: 0.0030679615757712823
  - label: 2^12 counts, position only; velocity.source observer 50 rad/s
    robot_sim.sensor.encoder_counts: 4096
    robot_sim.sensor.velocity: none
    passive_controller.velocity.source: observer
    passive_controller.velocity.bandwidth: 50.0
    passive_controller.energy_correction.position_tolerance: 0.0030679615757712823
  - label: 2^16 counts, differenced velocity; velocity.source measured
    robot_sim.sensor.encoder_counts: 65536
    robot_sim.sensor.velocity: differenced
    passive_controller.velocity.source: measured
    passive_controller.energy_correction.position_tolerance: 0.00019174759848570515
  - label: 2^16 counts, differenced velocity; velocity.source difference
    robot_sim.sensor.encoder_counts: 65536
    robot_sim.sensor.velocity: differenced
    passive_controller.velocity.source: difference
    passive_controller.energy_correction.position_tolerance: 0.00019174759848570515
  - label: 2^16 counts, differenced velocity; velocity.source filter 50 Hz
    robot_sim.sensor.encoder_counts: 65536
    robot_sim.sensor.velocity: differenced
    passive_controller.velocity.source: filter
    passive_controller.velocity.cutoff_hz: 50.0
    passive_controller.energy_correction.position_tolerance: 0.00019174759848570515
  - label: 2^16 counts, differenced velocity; velocity.source observer 200 rad/s
    robot_sim.sensor.encoder_counts: 65536
    robot_sim.sensor.velocity: differenced
    passive_controller.velocity.source: observer
    passive_controller.velocity.bandwidth: 200.0
    passive_controller.energy_correction.position_tolerance: 0.00019174759848570515
  - label: 2^16 counts, differenced velocity; velocity.source observer 50 rad/s
    robot_sim.sensor.encoder_counts: 65536
    robot_sim.sensor.velocity: differenced
    passive_controller.velocity.source: observer
    passive_controller.velocity.bandwidth: 50.0
    passive_controller.energy_correction.position_tolerance: 0.00019174759848570515
  - label: exact q, velocity noise 1e-3 rad/s; velocity.source measured
    robot_sim.sensor.velocity_noise: 0.001
    passive_controller.velocity.source: measured
  - label: exact q, velocity noise 1e-3 rad/s; velocity.source difference
    robot_sim.sensor.velocity_noise: 0.001
    passive_controller.velocity.source: difference
  - label: exact q, velocity noise 1e-3 rad/s; velocity.source filter 50 Hz
    robot_sim.sensor.velocity_noise: 0.001
    passive_controller.velocity.source: filter
    passive_controller.velocity.cutoff_hz: 50.0
  - label: exact q, velocity noise 1e-3 rad/s; velocity.source observer 200 rad/s
    robot_sim.sensor.velocity_noise: 0.001
    passive_controller.velocity.source: observer
    passive_controller.velocity.bandwidth: 200.0
  - label: exact q, velocity noise 1e-3 rad/s; velocity.source observer 50 rad/s
    robot_sim.sensor.velocity_noise: 0.001
    passive_controller.velocity.source: observer
    passive_controller.velocity.bandwidth: 50.0
  - label: position noise 1e-5 rad, position only; velocity.source difference
    robot_sim.sensor.position_noise: 1.0e-05
    robot_sim.sensor.velocity: none
    passive_controller.velocity.source: difference
  - label: position noise 1e-5 rad, position only; velocity.source filter 50 Hz
    robot_sim.sensor.position_noise: 1.0e-05
    robot_sim.sensor.velocity: none
    passive_controller.velocity.source: filter
    passive_controller.velocity.cutoff_hz: 50.0
  - label: position noise 1e-5 rad, position only; velocity.source observer 200 rad/s
    robot_sim.sensor.position_noise: 1.0e-05
    robot_sim.sensor.velocity: none
    passive_controller.velocity.source: observer
    passive_controller.velocity.bandwidth: 200.0
  - label: position noise 1e-5 rad, position only; velocity.source observer 50 rad/s
    robot_sim.sensor.position_noise: 1.0e-05
    robot_sim.sensor.velocity: none
    passive_controller.velocity.source: observer
    passive_controller.velocity.bandwidth: 50.0
  recordings: true
  measure: passive_compensation_ros.studies.sensor_study:measure
