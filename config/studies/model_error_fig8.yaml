# What does a wrong model cost? Fig. 8 generalised: the controller's link masses each 30 % off
# either way (its lengths, the first link's, too), the true arm the benchmark's. 75 runs of 20 s,
# ~3 min on 2 cores.
#   study config/studies/model_error_fig8.yaml
study:
  scenario: fig8_mismatch.yaml
  duration: 20.0
  sweep:
    passive_controller.model.link_masses[0]: [0.7, 0.85, 1.0, 1.15, 1.3]
    passive_controller.model.link_masses[1]: [0.7, 0.85, 1.0, 1.15, 1.3]
    passive_controller.model.link_lengths[0]: [0.7, 1.0, 1.3]
  metrics: [kinetic_drift, final_misalignment_deg]
  figures:
    - {x: 'passive_controller.model.link_masses[0]', y: 'passive_controller.model.link_masses[1]',
       metric: kinetic_drift, where: {'passive_controller.model.link_lengths[0]': 1.0},
       title: 'true kinetic energy drift, the lengths right'}
    - {x: 'passive_controller.model.link_masses[0]', y: 'passive_controller.model.link_masses[1]',
       metric: final_misalignment_deg, where: {'passive_controller.model.link_lengths[0]': 1.0}}
    - {x: 'passive_controller.model.link_lengths[0]', metric: kinetic_drift,
       where: {'passive_controller.model.link_masses[0]': 1.0,
               'passive_controller.model.link_masses[1]': 1.0}}
