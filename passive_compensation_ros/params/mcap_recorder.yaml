# Parameters of mcap_recorder, in generate_parameter_library's form.
# Read by passive_compensation_ros.params.schema: the nodes declare from it, --help and the
# README's parameter reference are made from it. Validators: gpl's gt<>, gt_eq<>, lt<>, lt_eq<>,
# lower_element_bounds<>, upper_element_bounds<>, one_of<>; element_gt<> (a strict lower bound on
# every element) is ours.
mcap_recorder:
  path:
    type: string
    default_value: ''
    description: 'output MCAP file; '''' = runs/recording-<date>-<time>.mcap (an existing file is never overwritten by the default)'
    read_only: true
  topics:
    type: string_array
    default_value: ['joint_states', 'effort_controller/commands', 'passive_controller/energy', 'disturbance', 'robot_sim/true_state', 'robot_sim/contact', 'robot_description', 'passive_controller/markers', '/clock', '/parameter_events']
    description: 'topics to record (relative names resolve in the node''s namespace)'
    read_only: true
  compression:
    type: string
    default_value: 'zstd'
    description: 'chunk compression: zstd, lz4 or none'
    read_only: true
    validation:
      one_of<>: [['zstd', 'lz4', 'none']]
  chunk_size:
    type: int
    default_value: 262144
    description: 'bytes per chunk: a hard kill loses at most one chunk'
    read_only: true
  record_parameters_of:
    type: string_array
    default_value: ['robot_sim', 'passive_controller']
    description: 'nodes whose parameters are stored as metadata'
    read_only: true
  record_tf:
    type: bool
    default_value: true
    description: 'write /tf and /tf_static (tf2_msgs/msg/TFMessage) into the recording from joint_states and the robot_description heard: one /tf message per state (no tf2_msgs wheel exists to publish them; a ROS install''s robot_state_publisher publishes them live)'
    read_only: true
  thread_priority:
    type: int
    default_value: 0
    description: 'SCHED_FIFO priority of the recorder''s threads; 0 = leave the scheduler alone (the default: the recorder must never take time from the control loop)'
    read_only: true
    validation:
      gt_eq<>: [0]
      lt_eq<>: [99]
  lock_memory:
    type: bool
    default_value: false
    description: 'mlockall the process''s current and future pages'
    read_only: true
  cpu_affinity:
    type: int_array
    default_value: []
    description: 'the cores the recorder may run on (e.g. the ones the control loop does not use); [] = any'
    read_only: true
    validation:
      lower_element_bounds<>: [0]
