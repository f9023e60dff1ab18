# Parameters of mcap_replay, in generate_parameter_library's form.
# Read by passive_compensation_ros.params.schema: the nodes declare from it, --help and the
# README's parameter reference are made from it. Validators: gpl's gt<>, gt_eq<>, lt<>, lt_eq<>,
# lower_element_bounds<>, upper_element_bounds<>, one_of<>; element_gt<> (a strict lower bound on
# every element) is ours.
mcap_replay:
  path:
    type: string
    default_value: 'run.mcap'
    description: 'MCAP file to replay'
    read_only: true
  rate:
    type: double
    default_value: 1.0
    description: 'time scale: 2.0 = twice as fast as recorded'
    read_only: true
    validation:
      gt<>: [0.0]
  topics:
    type: string_array
    default_value: []
    description: 'topics to replay; [] = all but /parameter_events'
    read_only: true
  remap:
    type: string_array
    default_value: []
    description: 'renames, each ''from:=to'' (recorded name := published name)'
    read_only: true
  publish_clock:
    type: bool
    default_value: false
    description: 'publish /clock from the recording''s time'
    read_only: true
  loop:
    type: bool
    default_value: false
    description: 'start over at the end'
    read_only: true
  start_delay:
    type: double
    default_value: 0.5
    description: 'wall seconds to wait for subscribers before the first message'
    read_only: true
    validation:
      gt_eq<>: [0.0]
