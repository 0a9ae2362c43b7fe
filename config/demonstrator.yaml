# demonstrator parameters. Use: demonstrator --ros-args --params-file config/demonstrator.yaml
/**:
  ros__parameters:
    task: 'bimanual_arms'   # bimanual_hands | bimanual_arms | lwr_plane | lwr_alpha | lwr_position
    n: 0                    # postures (keyframes) or sequences to teach; 0: all
    seed: 0
    samples: 20             # postures per sequence of the DLR sets
    mode: 'auto'            # keyframes | sequences | auto (sequences for lwr_alpha/lwr_position)
    rate: 10.0              # Hz, streaming rate of sequences
    tolerance: 0.01         # rad (m for bimanual_hands): posture reached
    settle_timeout: 5.0     # s per posture
    driver_timeout: 20.0    # s to wait for sim_driver
    recorder: 'recorder'    # namespace of recorder/capture, recorder/start, recorder/stop
    use_recorder: 'auto'    # auto | true | false
    recorder_wait: 3.0      # s (auto): how long to look for the recorder
    service_timeout: 10.0   # s per recorder call
    strict: false           # exit 1 when a posture is missed or a recorder call fails
    tick: 50.0              # Hz, state machine
