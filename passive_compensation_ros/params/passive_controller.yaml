# Parameters of passive_controller, in generate_parameter_library's form.
# Read by passive_compensation_ros.params.schema: the nodes declare from it, --help and the
# README's parameter reference are made from it. Validators: gpl's gt<>, gt_eq<>, lt<>, lt_eq<>,
# lower_element_bounds<>, upper_element_bounds<>, one_of<>; element_gt<> (a strict lower bound on
# every element) is ours.
passive_controller:
  beta:
    type: double
    default_value: 1.5
    description: 'convergence gain of eq. (12) [1/s]; Theorem 2 needs beta > beta_0 (eq. 13); below 1e-3 (a time constant of 17 min) the steering is off in all but name'
    read_only: false
    validation:
      gt_eq<>: [0.001]
      lt_eq<>: [10000.0]
  w_min:
    type: double
    default_value: 1e-06
    description: '|w| below which tau_a is switched off (paper footnote 1)'
    read_only: false
    validation:
      gt_eq<>: [0.0]
      lt_eq<>: [1000.0]
  enabled:
    type: bool
    default_value: true
    description: 'false: tau_a off, only -dU (and gravity compensation) commanded'
    read_only: false
  energy_correction.enabled:
    type: bool
    default_value: true
    description: 'keep <tau|qdot> = 0 (or U_k + U constant) between samples: correct the zero-order-hold energy error along qdot (false = plain hold)'
    read_only: false
  energy_correction.max_speed_change:
    type: double
    default_value: 0.05
    description: 'the correction changes |qdot| by at most this fraction per sample'
    read_only: false
    validation:
      gt<>: [0.0]
      lt_eq<>: [1.0]
  energy_correction.period:
    type: double
    default_value: 0.0
    description: 'sample period [s] for the first command''s correction; 0 = learned from the joint_states stamps'
    read_only: false
    validation:
      gt_eq<>: [0.0]
  energy_correction.midpoint:
    type: bool
    default_value: true
    description: 'evaluate the law at the state predicted for the middle of the hold interval (zero-order hold delays a command by h/2 on average)'
    read_only: false
  energy_correction.hold_memory:
    type: double
    default_value: 10.0
    description: 'how long the longest command age and hold seen (read off the reported effort) are remembered [s]'
    read_only: false
    validation:
      gt<>: [0.0]
  energy_correction.steering_tolerance:
    type: double
    default_value: 0.0001
    description: 'with delay or held commands (D > 0): the steering is scaled so that (D + 1) times its one-sample work stays within this fraction of the kinetic energy'
    read_only: false
    validation:
      gt<>: [0.0]
  energy_correction.assumed_delay:
    type: int
    default_value: 2
    description: 'the delay and hold [samples] assumed when the reported effort matches none of the commands (e.g. measured torque)'
    read_only: false
    validation:
      gt_eq<>: [0]
      lt_eq<>: [1000]
  energy_correction.fallback_error:
    type: double
    default_value: 0.01
    description: 'fall back to plain hold when |e| exceeds this fraction of the largest energy seen'
    read_only: false
    validation:
      gt<>: [0.0]
  energy_correction.resume_after:
    type: double
    default_value: 1.0
    description: 'resume the mode after this long without a fault [s] (doubled for each fallback after the first)'
    read_only: false
    validation:
      gt<>: [0.0]
  velocity.source:
    type: string
    default_value: 'measured'
    description: 'the velocity the law uses: ''measured'' (the joint_states velocity), ''difference'' (of positions), ''filter'' (a first-order low-pass of the difference, velocity.cutoff_hz) or ''observer'' (a Luenberger observer on the model and the applied torque, velocity.bandwidth); all but measured also read states without velocities'
    read_only: false
    validation:
      one_of<>: [['measured', 'difference', 'filter', 'observer']]
  velocity.cutoff_hz:
    type: double
    default_value: 50.0
    description: 'velocity.source filter: cutoff of the low-pass [Hz]'
    read_only: false
    validation:
      gt<>: [0.0]
      lt_eq<>: [1000000.0]
  velocity.bandwidth:
    type: double
    default_value: 200.0
    description: 'velocity.source observer: bandwidth of the critically damped estimation error [rad/s]'
    read_only: false
    validation:
      gt<>: [0.0]
      lt_eq<>: [1000000.0]
  energy_correction.position_tolerance:
    type: double
    default_value: 0.0001
    description: 'an interval whose position change exceeds what the velocities explain by more than this [rad or m] is left out of the account (a wrap or re-homing); raise it to 2 counts on coarse encoders'
    read_only: false
    validation:
      gt_eq<>: [0.0]
      lt_eq<>: [1000.0]
  speed.target:
    type: double
    default_value: 0.0
    description: 'the speed the regulator holds, paid from its energy tank: kinetic energy U_k [J] or tip speed |J qdot| [m/s] (speed.quantity); 0 = off (the paper''s law)'
    read_only: false
    validation:
      gt_eq<>: [0.0]
      lt_eq<>: [1000000.0]
  speed.quantity:
    type: string
    default_value: 'kinetic'
    description: 'what speed.target is: ''kinetic'' (U_k [J]) or ''tip_speed'' (|J qdot| [m/s])'
    read_only: false
    validation:
      one_of<>: [['kinetic', 'tip_speed']]
  speed.gain:
    type: double
    default_value: 1.0
    description: 'the regulator asks for dU_k/dt = -gain (U_k - U*) [1/s]'
    read_only: false
    validation:
      gt<>: [0.0]
      lt_eq<>: [1000.0]
  speed.tank:
    type: double
    default_value: 0.0
    description: 'energy in the regulator''s tank at start [J]: it injects no more than this plus what it removed (0: it can only slow the arm)'
    read_only: true
    validation:
      gt_eq<>: [0.0]
      lt_eq<>: [1000000.0]
  speed.max_change:
    type: double
    default_value: 0.05
    description: 'the regulator changes |qdot| by at most this fraction per sample (a command held D + 1 samples included)'
    read_only: false
    validation:
      gt<>: [0.0]
      lt_eq<>: [1.0]
  damping.gain:
    type: double
    default_value: 0.0
    description: 'd of the damping added after the law, tau_d = -d g qdot (joint) or -d J'' J qdot (task) [1/s]: the arm settles at a minimum of U; 0 = the paper''s law (U_k + U kept)'
    read_only: false
    validation:
      gt_eq<>: [0.0]
      lt_eq<>: [10000.0]
  damping.space:
    type: string
    default_value: 'joint'
    description: 'what the damping slows: ''joint'' (every motion, U_k) or ''task'' (the tip''s velocity J qdot; a redundant arm''s self-motion stays free)'
    read_only: false
    validation:
      one_of<>: [['joint', 'task']]
  limits.margin:
    type: double
    default_value: 0.0
    description: 'width of the joint-limit barrier inside each URDF position limit [rad or m]: U_b = k delta^3 / (6 margin) of the depth delta into it, a conservative term of U (tau = tau_a - dU - dU_b); 0 = no barrier'
    read_only: false
    validation:
      gt_eq<>: [0.0]
      lt_eq<>: [1.0]
  limits.stiffness:
    type: double
    default_value: 100.0
    description: 'k of the barrier: its stiffness at the limit [N m/rad], lowered on a joint where its force there (k margin / 2) would exceed half the torque limit; it holds k margin^2 / 6 J at the limit, and no joint reaches its limit while the arm has less energy to spend than that'
    read_only: false
    validation:
      gt<>: [0.0]
      lt_eq<>: [1000000.0]
  beta_auto.enabled:
    type: bool
    default_value: false
    description: 'beta set from beta_0 (eq. 13) as the arm moves: max(beta_auto.min, (1 + beta_auto.margin) beta_0), smoothed over 0.05 s; beta is then only the first sample''s'
    read_only: false
  beta_auto.margin:
    type: double
    default_value: 2.0
    description: 'beta_auto keeps beta this fraction above beta_0 (2: beta = 3 beta_0, which tracked Fig. 6, the two-link and the Panda circles better than their hand-picked beta)'
    read_only: false
    validation:
      gt<>: [0.0]
      lt_eq<>: [100.0]
  beta_auto.min:
    type: double
    default_value: 1.0
    description: 'the smallest beta beta_auto sets [1/s]'
    read_only: false
    validation:
      gt<>: [0.0]
      lt_eq<>: [10000.0]
  markers_rate:
    type: double
    default_value: 10.0
    description: 'rate of passive_controller/markers (visualization_msgs/MarkerArray: the desired curve or target, the tip trail, J w at the tip) [Hz of the states'' stamps]; 0 = none'
    read_only: true
    validation:
      gt_eq<>: [0.0]
      lt_eq<>: [10000.0]
