# Parameters of model (robot_sim and passive_controller), in generate_parameter_library's form.
# Read by passive_compensation_ros.params.schema: the nodes declare from it, --help and the
# README's parameter reference are made from it. Validators: gpl's gt<>, gt_eq<>, lt<>, lt_eq<>,
# lower_element_bounds<>, upper_element_bounds<>, one_of<>; element_gt<> (a strict lower bound on
# every element) is ours.
model:
  model.urdf:
    type: string
    default_value: ''
    description: 'URDF of the robot: a path or package://pkg/... (the ament index, else the venv''s example-robot-data); '''' = the built-in benchmark two-link arm'
    read_only: true
  model.robot_description:
    type: string
    default_value: ''
    description: 'the URDF text itself (ROS''s robot_description), instead of model.urdf'
    read_only: true
  model.locked_joints:
    type: string_array
    default_value: []
    description: 'joints fixed at model.locked_positions (a gripper''s fingers, a fixed axis); joint_states then carries the others'
    read_only: true
  model.locked_positions:
    type: double_array
    default_value: []
    description: 'positions of model.locked_joints [rad or m]; [] = 0 each'
    read_only: true
    validation:
      lower_element_bounds<>: [-1000.0]
      upper_element_bounds<>: [1000.0]
  model.tip_frame:
    type: string
    default_value: ''
    description: 'frame whose position the task-space potential uses; '''' = the last frame'
    read_only: true
  model.link_lengths:
    type: double_array
    default_value: [1.0, 1.0]
    description: 'built-in arm: link lengths [m]'
    read_only: true
    validation:
      element_gt<>: [0.0]
  model.link_masses:
    type: double_array
    default_value: [1.0, 1.0]
    description: 'built-in arm: link masses [kg] (uniform rods, I = m l^2/12)'
    read_only: true
    validation:
      element_gt<>: [0.0]
  model.gravity:
    type: bool
    default_value: false
    description: 'gravity along -z in the model (eq. 8 assumes it compensated)'
    read_only: true
