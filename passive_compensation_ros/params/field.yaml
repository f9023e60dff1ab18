# The curve field, shared by passive_controller and pvfc_controller, in generate_parameter_library's
# form (see passive_controller.yaml).
field:
  field.type:
    type: string
    default_value: 'constant'
    description: '''constant'' (eq. 12 with w = field.w), ''potential'' (eq. 14, w = g^-1 dU) or ''task_curve'' (a circle or ellipse of the tip frame, curve.*)'
    read_only: false
    validation:
      one_of<>: [['constant', 'potential', 'task_curve']]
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
  curve.shape:
    type: string
    default_value: 'circle'
    description: 'field.type task_curve: ''circle'' (curve.radius), ''ellipse'' (curve.axes, curve.major) or ''path'' (curve.points, curve.closed, curve.dimension)'
    read_only: false
    validation:
      one_of<>: [['circle', 'ellipse', 'path']]
  curve.points:
    type: double_array
    default_value: []
    description: 'curve.shape path: the waypoints, flat: x, y (curve.dimension 2, in the base x-y plane) or x, y, z of each [m], joined by a C2 cubic spline'
    read_only: false
    validation:
      lower_element_bounds<>: [-1000.0]
      upper_element_bounds<>: [1000.0]
  curve.closed:
    type: bool
    default_value: true
    description: 'curve.shape path: true = a loop (periodic spline), false = open: the tip flows to the last waypoint and stops there'
    read_only: false
  curve.dimension:
    type: int
    default_value: 2
    description: 'curve.shape path: numbers per waypoint in curve.points: 2 (planar) or 3'
    read_only: false
    validation:
      one_of<>: [[2, 3]]
  curve.center:
    type: double_array
    default_value: [0.0, 1.2]
    description: 'centre of the curve [m]: [x, y] (planar, in the base x-y plane) or [x, y, z]'
    read_only: false
    validation:
      lower_element_bounds<>: [-1000.0]
      upper_element_bounds<>: [1000.0]
  curve.radius:
    type: double
    default_value: 0.4
    description: 'circle radius [m]'
    read_only: false
    validation:
      gt<>: [0.0]
      lt_eq<>: [1000.0]
  curve.axes:
    type: double_array
    default_value: [0.5, 0.3]
    description: 'ellipse semi-axes [m]: along curve.major, across it'
    read_only: false
    validation:
      element_gt<>: [0.0]
      upper_element_bounds<>: [1000.0]
  curve.major:
    type: double_array
    default_value: [1.0, 0.0, 0.0]
    description: 'ellipse major-axis direction (projected on the curve''s plane)'
    read_only: false
    validation:
      lower_element_bounds<>: [-1000.0]
      upper_element_bounds<>: [1000.0]
  curve.normal:
    type: double_array
    default_value: [0.0, 0.0, 1.0]
    description: 'normal of the curve''s plane (3-D curves; planar ones lie in the x-y plane)'
    read_only: false
    validation:
      lower_element_bounds<>: [-1000.0]
      upper_element_bounds<>: [1000.0]
  curve.gain:
    type: double
    default_value: 3.0
    description: 'k of the guiding field v = sigma t - k (distance terms) [1/m]: how fast the tip turns onto the curve'
    read_only: false
    validation:
      gt<>: [0.0]
      lt_eq<>: [1000000.0]
  curve.sense:
    type: int
    default_value: 1
    description: 'sense of travel: 1 (counter-clockwise about curve.normal) or -1'
    read_only: false
    validation:
      one_of<>: [[1, -1]]
  curve.posture_gain:
    type: double
    default_value: 0.0
    description: 'redundant arms: k_n of the null-space posture term -k_n N (q - curve.q_rest) (J w = v still) [1/s]; 0 = none'
    read_only: false
    validation:
      gt_eq<>: [0.0]
      lt_eq<>: [1000000.0]
  curve.q_rest:
    type: double_array
    default_value: []
    description: 'the posture term''s rest configuration, one entry per joint; [] = 0 each'
    read_only: false
    validation:
      lower_element_bounds<>: [-1000.0]
      upper_element_bounds<>: [1000.0]
