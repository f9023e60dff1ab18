# compare as a study: Fig. 6 under plain hold, the energy mode and PVFC (Li-Horowitz), at 100 Hz
# and 1 kHz, through the ROS loop, each run recorded and measured from its recording
# (studies.compare.measure). `compare config/fig6_lines.yaml` runs the same study and writes its
# table, compare.md; `study config/studies/compare_fig6.yaml` gives the parquet and study.md.
study:
  scenario: fig6_lines.yaml
  loop: ros
  sweep:
    robot_sim.rate_hz:
    - 100.0
    - 1000.0
  cases:
  - label: ours, plain hold
    passive_controller.energy_correction.enabled: false
  - label: ours, energy mode
    passive_controller.energy_correction.enabled: true
  - label: PVFC (Li-Horowitz)
    controller: pvfc_controller
  recordings: true
  measure: passive_compensation_ros.studies.compare:measure
