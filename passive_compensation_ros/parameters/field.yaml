# The curve field, shared by passive_controller and pvfc_controller, in generate_parameter_library's
# form (see passive_controller.yaml).
field:
  field.type:
    type: string
    default_value: 'constant'
    description: '''constant'' (eq. 12 with w = field.w) or ''potential'' (eq. 14, w = g^-1 dU)'
    read_only: false
    validation:
      one_of<>: [['constant', 'potential']]
  field.w:
    type: double_array
    default_value: [1.0, -2.0]
    description: 'constant field w, one entry per joint, nonzero [rad/s]'
    read_only: false
    validation:
      lower_element_bounds<>: [-1000.0]
      upper_element_bounds<>: [1000.0]
  potential.target:
    type: double_array
    default_value: [0.0, 1.0]
    description: 'task-space minimum of U [m] (tip x, y)'
    read_only: false
    validation:
      lower_element_bounds<>: [-1000.0]
      upper_element_bounds<>: [1000.0]
  potential.mu:
    type: double
    default_value: 1.0
    description: 'Hessian of U at the minimum = mu g (Section V) [1/s^2]'
    read_only: false
    validation:
      gt<>: [0.0]
      lt_eq<>: [1000000.0]
  potential.space:
    type: string
    default_value: 'task'
    description: '''task'': U = 1/2 (x - x*)''K(x - x*) on the tip frame''s position (K = mu times the task-space inertia at the minimum; any arm with at least as many joints as coordinates); ''joint'': U = 1/2 mu (q - q*)''g(q*)(q - q*)'
    read_only: false
    validation:
      one_of<>: [['task', 'joint']]
  potential.q_star:
    type: double_array
    default_value: []
    description: 'potential.space joint: the minimum q*, one entry per joint [rad or m]; [] = 0 each'
    read_only: false
    validation:
      lower_element_bounds<>: [-1000.0]
      upper_element_bounds<>: [1000.0]
