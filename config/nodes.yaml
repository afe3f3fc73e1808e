# The nodes' own parameters, one section per node name (ros2 run sus plant --ros-args
# --params-file config/nodes.yaml); their meanings: ros2 param describe, or
# sus/node_parameters.py. A controller run under another name (__node:=...) reads the
# controller section by default all the same.
plant:
  ros__parameters:
    mode: realtime
    duration_s: 0.0                    # until stopped
    command_timeout_s: 1.0             # lockstep only
    wait_for_controller: true
    wait_for_node: ''
    realtime_priority: 50
    run_id: ''                         # given by sus up and sus bench
    watchdog_timeout_steps: 3          # 3 ms at 1 kHz
    publish_sensors: false
    fail_safe_current_A: 1.0           # half the current limit: medium damping
    owner: ''                          # the first controller to command
controller:
  ros__parameters:
    law: continuous_skyhook
    handover: state
    initial_state: active
    measurement: truth
    wait_for_node: ''
    realtime_priority: 50
    run_id: ''
    compute_delay_s: 0.0
road:
  ros__parameters:
    profile: pitch_mode
    lead_steps: 10
    wait_for_node: ''
    realtime_priority: 45              # below the plant and the controller, above a recorder
    run_id: ''
