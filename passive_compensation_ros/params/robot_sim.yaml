# Parameters of robot_sim, in generate_parameter_library's form.
# Read by passive_compensation_ros.params.schema: the nodes declare from it, --help and the
# README's parameter reference are made from it. Validators: gpl's gt<>, gt_eq<>, lt<>, lt_eq<>,
# lower_element_bounds<>, upper_element_bounds<>, one_of<>; element_gt<> (a strict lower bound on
# every element) is ours.
robot_sim:
  initial.q:
    type: double_array
    default_value: []
    description: 'initial joint positions [rad]; [] = zeros'
    read_only: true
  initial.qdot:
    type: double_array
    default_value: []
    description: 'initial joint velocities [rad/s]; [] = zeros'
    read_only: true
  rate_hz:
    type: double
    default_value: 1000.0
    description: 'integration and publishing rate [Hz]'
    read_only: true
    validation:
      gt<>: [0.0]
  substeps:
    type: int
    default_value: 1
    description: 'RK4 steps per sample'
    read_only: true
    validation:
      gt_eq<>: [1]
  plant.type:
    type: string
    default_value: 'rk4'
    description: 'what integrates the arm: ''rk4'' (ours, on Pinocchio: the reference) or ''mujoco'' (the MuJoCo physics engine, RK4, from the model''s URDF or plant.mjcf)'
    read_only: true
    validation:
      one_of<>: [['rk4', 'mujoco']]
  plant.urdf_dynamics:
    type: bool
    default_value: false
    description: 'mujoco: keep the URDF''s <dynamics> damping and friction, armature and joint limits as MuJoCo reads them (false: the arm of eqs. 8-9, plus plant.joint_*)'
    read_only: true
  plant.joint_limits:
    type: bool
    default_value: true
    description: 'the model''s position limits as hard stops of the plant (a URDF arm''s; the built-in arm has none): RK4 a stiff one-sided spring-damper whose work is reported, MuJoCo its limited joints (soft constraints)'
    read_only: true
  plant.mjcf:
    type: string
    default_value: ''
    description: 'mujoco: a MuJoCo model file to use instead of the URDF (joints matched by name; its friction, limits and contacts as written)'
    read_only: true
  plant.joint_damping:
    type: double_array
    default_value: []
    description: 'viscous friction d of each joint [N m s/rad]: tau_f = -d qdot; [] = none, one value = every joint'
    read_only: true
    validation:
      lower_element_bounds<>: [0.0]
  plant.joint_friction:
    type: double_array
    default_value: []
    description: 'Coulomb friction f of each joint [N m] (rk4: -f tanh(qdot / plant.friction_velocity); mujoco: its frictionloss); [] = none, one value = every joint'
    read_only: true
    validation:
      lower_element_bounds<>: [0.0]
  plant.friction_velocity:
    type: double
    default_value: 0.01
    description: 'rk4: the velocity over which the Coulomb friction''s sign is smoothed [rad/s]'
    read_only: true
    validation:
      gt<>: [0.0]
  environment.box_center:
    type: double_array
    default_value: []
    description: 'mujoco: centres of the boxes the tip can touch, 3 numbers per box [m, base frame]; [] = free space'
    read_only: true
  environment.box_size:
    type: double_array
    default_value: []
    description: 'their half sizes, 3 numbers per box [m]'
    read_only: true
    validation:
      lower_element_bounds<>: [0.0]
  environment.timeconst:
    type: double_array
    default_value: [0.02]
    description: 'MuJoCo''s soft-contact time constant of each box [s] (solref[0]; larger = more compliant); one value = every box'
    read_only: true
    validation:
      lower_element_bounds<>: [0.0]
  environment.dampratio:
    type: double_array
    default_value: [1.0]
    description: 'MuJoCo''s contact damping ratio of each box (solref[1]; 1 = critical); one value = every box'
    read_only: true
    validation:
      lower_element_bounds<>: [0.0]
  environment.friction:
    type: double_array
    default_value: [0.5]
    description: 'sliding friction coefficient of each box with the tip; one value = every box'
    read_only: true
    validation:
      lower_element_bounds<>: [0.0]
  environment.tip_radius:
    type: double
    default_value: 0.02
    description: 'the radius of the sphere at the tip frame that touches the boxes [m]'
    read_only: true
    validation:
      gt<>: [0.0]
  mode:
    type: string
    default_value: 'lockstep'
    description: '''lockstep'' (wait for each command) or ''realtime'' (wall-clock timer)'
    read_only: true
    validation:
      one_of<>: [['lockstep', 'realtime']]
  duration:
    type: double
    default_value: 0.0
    description: 'stop after this much sim time [s]; 0 = run until shut down'
    read_only: true
    validation:
      gt_eq<>: [0.0]
  lockstep_timeout:
    type: double
    default_value: 1.0
    description: 'lockstep: wall time to wait for a command before stepping with zero torque [s]'
    read_only: true
    validation:
      gt<>: [0.0]
  command_timeout:
    type: double
    default_value: 0.05
    description: 'realtime: a command older than this (wall) [s] is replaced by zero torque'
    read_only: true
    validation:
      gt<>: [0.0]
  max_command:
    type: double
    default_value: 1000.0
    description: 'commands with any |tau_i| above this [N m] are refused (zero torque applied)'
    read_only: true
    validation:
      gt<>: [0.0]
  max_disturbance:
    type: double
    default_value: 0.0
    description: 'external torques (scripted or on ''disturbance'') with any |tau_i| above this [N m] are refused; 0 = max_command'
    read_only: true
    validation:
      gt_eq<>: [0.0]
  disturbance.start:
    type: double_array
    default_value: []
    description: 'scripted pulses: start times [s]'
    read_only: true
  disturbance.duration:
    type: double_array
    default_value: []
    description: 'scripted pulses: durations [s]'
    read_only: true
  disturbance.torque:
    type: double_array
    default_value: []
    description: 'scripted pulses: n torques per pulse, concatenated [N m]'
    read_only: true
  wait_for_subscribers:
    type: int
    default_value: 1
    description: 'start once joint_states has this many subscribers (the controller, plus e.g. a recorder) and a command publisher is matched; 0 = start at once'
    read_only: true
    validation:
      gt_eq<>: [0]
  commands_labelled:
    type: bool
    default_value: true
    description: 'apply only commands that name the state they answer (passive_controller and pvfc_controller do: the label of their layout); a publisher without it never reaches the arm, and two answers to one state stop all commands (zero torque). false: any valid command on the topic is applied (a commander that does not label, e.g. a ros2_control controller)'
    read_only: true
  wait_for_clock_subscribers:
    type: int
    default_value: 0
    description: '... and /clock this many (a recorder on sim time)'
    read_only: true
    validation:
      gt_eq<>: [0]
  report_path:
    type: string
    default_value: ''
    description: 'write the run''s statistics (steps, timeouts; realtime: commands on time, state->command latency) as JSON here at the end; '''' = none'
    read_only: true
  command_delay:
    type: int
    default_value: 0
    description: 'lockstep: the answer to a state is first applied this many samples later (a transport delay)'
    read_only: true
    validation:
      gt_eq<>: [0]
  late_probability:
    type: double
    default_value: 0.0
    description: 'lockstep: at a tick, the newest command is late with this probability and the last applied one is held (seeded: late_seed)'
    read_only: true
    validation:
      gt_eq<>: [0.0]
      lt<>: [1.0]
  late_burst:
    type: int
    default_value: 1
    description: 'lockstep: a late command holds the last one for 1..late_burst ticks (uniform; a busy machine)'
    read_only: true
    validation:
      gt_eq<>: [1]
  late_seed:
    type: int
    default_value: 0
    description: 'lockstep: seed of the late-command draws (the same run every time)'
    read_only: true
  disturbance_topic.enabled:
    type: bool
    default_value: true
    description: 'accept external torques on the ''disturbance'' topic'
    read_only: false
  disturbance_topic.hold:
    type: double
    default_value: 0.1
    description: 'a ''disturbance'' message acts for this much sim time [s]'
    read_only: false
    validation:
      gt<>: [0.0]
  sensor.encoder_counts:
    type: int
    default_value: 0
    description: 'encoder counts per revolution: reported positions are quantized to 2 pi / counts [rad]; 0 = exact'
    read_only: true
    validation:
      gt_eq<>: [0]
      lt_eq<>: [1073741824]
  sensor.position_noise:
    type: double
    default_value: 0.0
    description: 'Gaussian noise on the reported positions, sigma [rad] (before quantization; seeded: sensor.seed)'
    read_only: true
    validation:
      gt_eq<>: [0.0]
      lt_eq<>: [1.0]
  sensor.velocity_noise:
    type: double
    default_value: 0.0
    description: 'Gaussian noise on the reported velocities, sigma [rad/s] (sensor.velocity exact)'
    read_only: true
    validation:
      gt_eq<>: [0.0]
      lt_eq<>: [100.0]
  sensor.velocity:
    type: string
    default_value: 'exact'
    description: 'what joint_states reports as velocity: ''exact'' (the plant''s, plus velocity_noise), ''differenced'' (of the reported positions, as many drives do) or ''none'' (position only)'
    read_only: true
    validation:
      one_of<>: [['exact', 'differenced', 'none']]
  sensor.latency:
    type: int
    default_value: 0
    description: 'the state reported at sample k is the measurement of sample k - latency [samples]'
    read_only: true
    validation:
      gt_eq<>: [0]
      lt_eq<>: [1000]
  sensor.seed:
    type: int
    default_value: 0
    description: 'seed of the sensor noise (the same run every time)'
    read_only: true
  thread_priority:
    type: int
    default_value: 50
    description: 'mode realtime: SCHED_FIFO priority of the node''s threads, its loop thread among them (1-99, set before DDS starts its threads, as ros2_control''s controller manager does; it needs rtprio: docs/realtime.md); 0 = leave the scheduler alone. Lockstep has no deadline and leaves it alone'
    read_only: true
    validation:
      gt_eq<>: [0]
      lt_eq<>: [99]
  lock_memory:
    type: bool
    default_value: true
    description: 'mode realtime: mlockall the process''s current and future pages (no page fault in the loop; needs memlock: docs/realtime.md)'
    read_only: true
  cpu_affinity:
    type: int_array
    default_value: []
    description: 'mode realtime: the cores the node''s threads may run on (e.g. [1] with isolcpus=1); [] = any'
    read_only: true
    validation:
      lower_element_bounds<>: [0]
