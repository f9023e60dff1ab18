# Parameters of viewer, in generate_parameter_library's form.
# Read by passive_compensation_ros.params.schema: the nodes declare from it, --help and the
# README's parameter reference are made from it. Validators: gpl's gt<>, gt_eq<>, lt<>, lt_eq<>,
# lower_element_bounds<>, upper_element_bounds<>, one_of<>; element_gt<> (a strict lower bound on
# every element) is ours.
viewer:
  rate_hz:
    type: double
    default_value: 30.0
    description: 'most redraws per second (of wall time); joint_states in between are skipped'
    read_only: true
    validation:
      gt<>: [0.0]
  meshes:
    type: string
    default_value: 'auto'
    description: 'the URDF''s meshes to draw: visual, collision, or auto (visual unless their files hold more than 8 MB)'
    read_only: true
    validation:
      one_of<>: [['auto', 'visual', 'collision']]
  markers_topic:
    type: string
    default_value: 'passive_controller/markers'
    description: 'the MarkerArray whose id 0 (the desired curve or target) is drawn; '''' = none'
    read_only: true
  trail:
    type: int
    default_value: 300
    description: 'tip positions in the trail (one per redraw; 0 = no trail)'
    read_only: true
    validation:
      gt_eq<>: [0]
