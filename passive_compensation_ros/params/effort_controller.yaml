# What every effort controller node here shares (passive_controller, pvfc_controller): the torque
# limit, the command order, the state checks, the energy topic. generate_parameter_library's form
# (see passive_controller.yaml).
effort_controller:
  torque_limit:
    type: double
    default_value: 0.0
    description: 'max |tau_i| [N m]; 0 = the model''s: its smallest URDF effort limit, or 50 N m for the built-in arm; scales the whole vector (keeps power continuity)'
    read_only: false
    validation:
      gt_eq<>: [0.0]
      lt_eq<>: [1000000.0]
  joints:
    type: string_array
    default_value: []
    description: 'command order (the effort controller''s joints); [] = the model''s joints'
    read_only: true
  state_timeout:
    type: double
    default_value: 0.5
    description: 'no joint_states for this long [s, wall]: report it (never a stale command)'
    read_only: true
    validation:
      gt<>: [0.0]
  joint_limit_tolerance:
    type: double
    default_value: 0.1
    description: 'states further than this outside the model''s position limits [rad or m] get gravity compensation only (no field, no steering) until the arm is back inside, with a warning (an arm at its stop, or a calibration off)'
    read_only: true
    validation:
      gt_eq<>: [0.0]
  publish_energy:
    type: bool
    default_value: true
    description: 'publish the node''s ~/energy (built after the command is out, and only while it has a subscriber)'
    read_only: true
  energy_rate:
    type: double
    default_value: 0.0
    description: 'rate of ~/energy [Hz of the states'' stamps]; 0 = one per sample'
    read_only: true
    validation:
      gt_eq<>: [0.0]
      lt_eq<>: [1000000.0]
  thread_priority:
    type: int
    default_value: 50
    description: 'SCHED_FIFO priority of the node''s threads (1-99, set before DDS starts its threads, as ros2_control''s controller manager does; it needs rtprio: docs/realtime.md); 0 = leave the scheduler alone'
    read_only: true
    validation:
      gt_eq<>: [0]
      lt_eq<>: [99]
  lock_memory:
    type: bool
    default_value: true
    description: 'mlockall the process''s current and future pages (no page fault on the control path; needs memlock: docs/realtime.md)'
    read_only: true
  cpu_affinity:
    type: int_array
    default_value: []
    description: 'the cores the node''s threads may run on (e.g. [1] with isolcpus=1); [] = any'
    read_only: true
    validation:
      lower_element_bounds<>: [0]
  model.robot_description_topic:
    type: bool
    default_value: false
    description: 'take the model''s URDF from the robot_description topic (std_msgs/String, transient local), as ros2_control controllers do; model.urdf and model.robot_description stay empty; until it arrives nothing is commanded'
    read_only: true
