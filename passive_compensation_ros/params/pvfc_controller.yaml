# Parameters of pvfc_controller (Li-Horowitz passive velocity field control, passive_compensation_ros.control.pvfc),
# in generate_parameter_library's form (see passive_controller.yaml). The field (V = w) and the
# model are the same parameters as passive_controller's.
pvfc_controller:
  E_bar:
    type: double
    default_value: 2.0
    description: 'kinetic energy of the augmented field V_bar [J]; must exceed max 1/2 V''M(q)V over the arm''s configurations (checked, with the number)'
    read_only: false
    validation:
      gt<>: [0.0]
      lt_eq<>: [1000000.0]
  E_bar_check:
    type: bool
    default_value: true
    description: 'refuse an E_bar at or below max 1/2 V''M(q)V over the configuration grid (false, for a field that grows without bound near singular configurations, as a task-space curve''s does: where 1/2 V''MV exceeds E_bar, V_r = 0 there and the energy topic says saturated)'
    read_only: true
  gamma:
    type: double
    default_value: 1.0
    description: 'gain turning the augmented velocity onto beta V_bar [1/(J s)]'
    read_only: false
    validation:
      gt<>: [0.0]
      lt_eq<>: [1000000.0]
  flywheel_inertia:
    type: double
    default_value: 0.1
    description: 'inertia m_r of the fictitious flywheel [kg m^2]'
    read_only: true
    validation:
      gt<>: [0.0]
      lt_eq<>: [1000000.0]
  flywheel_velocity:
    type: double
    default_value: 0.0
    description: 'the flywheel''s velocity at start [rad/s]'
    read_only: true
    validation:
      gt_eq<>: [-1000000.0]
      lt_eq<>: [1000000.0]
  flywheel_update:
    type: string
    default_value: 'exchange'
    description: '''exchange'': the flywheel gives up the work the held torque did on the robot (augmented energy exact under zero-order hold); ''torque'': it integrates its own held torque'
    read_only: true
    validation:
      one_of<>: [['exchange', 'torque']]
  max_speed_change:
    type: double
    default_value: 0.05
    description: 'exchange: where the flywheel cannot pay an interval''s work, the damping that hands it over changes |qdot| by at most this fraction per sample'
    read_only: false
    validation:
      gt<>: [0.0]
      lt_eq<>: [1.0]
  period:
    type: double
    default_value: 0.0
    description: 'sample period [s] for the first command; 0 = learned from the joint_states stamps'
    read_only: true
    validation:
      gt_eq<>: [0.0]
