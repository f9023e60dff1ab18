# How fast and how close does the tip reach the circle, and at what torque? The two-link circle
# (10 s), beta against the curve field's gain. 30 runs, under a minute on 2 cores.
#   study config/studies/gain_circle.yaml
study:
  scenario: two_link_circle.yaml
  duration: 10.0
  sweep:
    passive_controller.beta: {log: [0.5, 20.0], n: 6}
    passive_controller.curve.gain: [1.0, 2.0, 5.0, 10.0, 20.0]
  metrics: [curve_reach_s, curve_distance_final_m, max_abs_torque, kinetic_drift, beta0_max,
            fraction_beta_above_beta0]
  figures:
    - {x: passive_controller.curve.gain, y: passive_controller.beta, metric: curve_reach_s,
       title: 'the time from which the tip stays within 1 mm of the circle [s]'}
    - {x: passive_controller.curve.gain, y: passive_controller.beta, metric: curve_distance_final_m,
       threshold: 1.0e-3}
    - {x: passive_controller.curve.gain, y: passive_controller.beta, metric: max_abs_torque}
    - {x: passive_controller.curve.gain, y: passive_controller.beta,
       metric: fraction_beta_above_beta0, title: 'the fraction of the run with beta > beta_0'}
