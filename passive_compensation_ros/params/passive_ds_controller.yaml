# Parameters of passive_ds_controller (Kronander-Billard passive DS, passive_compensation_ros.control.passive_ds),
# in generate_parameter_library's form (see passive_controller.yaml). The field and the model are
# the same parameters as passive_controller's: a task-space field (field.type task_curve, or
# potential with potential.space task), whose f(x) the controller tracks.
passive_ds_controller:
  ds.lambda1:
    type: double
    default_value: 20.0
    description: 'lambda_1: the damping along f(x), D''s first eigenvalue [N s/m]; F = -D (xdot - f(x)) drives the tip with lambda_1 f'
    read_only: false
    validation:
      gt<>: [0.0]
      lt_eq<>: [100000.0]
  ds.lambda2:
    type: double
    default_value: 20.0
    description: 'lambda_2: the damping across f(x), D''s other eigenvalues [N s/m]'
    read_only: false
    validation:
      gt_eq<>: [0.0]
      lt_eq<>: [100000.0]
  ds.speed:
    type: double
    default_value: 0.2
    description: 'a curve''s f(x) = speed v(x): the tip speed asked for on the curve [m/s] (v is the guiding field of curve.*, unit along the curve)'
    read_only: false
    validation:
      gt<>: [0.0]
      lt_eq<>: [100.0]
  ds.target_gain:
    type: double
    default_value: 1.0
    description: 'a target''s f(x) = -gamma (x - potential.target): gamma [1/s] (a conservative f, V_c = gamma/2 |x - x*|^2)'
    read_only: false
    validation:
      gt<>: [0.0]
      lt_eq<>: [1000.0]
  ds.null_damping:
    type: double
    default_value: 0.5
    description: 'd_n: damping of a redundant arm''s self-motion, -d_n (I - J+ J) qdot [N m s/rad] (passive; F does not see that motion)'
    read_only: false
    validation:
      gt_eq<>: [0.0]
      lt_eq<>: [10000.0]
  ds.posture_stiffness:
    type: double
    default_value: 0.0
    description: 'k_p of a redundant arm''s posture spring in the null space, -k_p (I - J+ J) (q - curve.q_rest) [N m/rad]; not conservative once projected, so paid from the tank (scaled by beta)'
    read_only: false
    validation:
      gt_eq<>: [0.0]
      lt_eq<>: [10000.0]
  ds.tank_max:
    type: double
    default_value: 2.0
    description: 's_max: the most the tank holds [J]; what the damping gives it beyond is let go'
    read_only: false
    validation:
      gt<>: [0.0]
      lt_eq<>: [1000000.0]
  ds.tank_min:
    type: double
    default_value: 0.0
    description: 's_min: the non-conservative part of f is commanded only as far as the tank can pay above this [J]'
    read_only: false
    validation:
      gt_eq<>: [0.0]
      lt_eq<>: [1000000.0]
  ds.tank_initial:
    type: double
    default_value: 1.0
    description: 's(0): the tank''s energy at start [J], within [ds.tank_min, ds.tank_max]'
    read_only: true
    validation:
      gt_eq<>: [0.0]
      lt_eq<>: [1000000.0]
