# sim_driver parameters (bimanual_arms). Use: sim_driver --ros-args --params-file config/sim_driver.yaml
/**:
  ros__parameters:
    robot: 'bimanual_arms'
    rate: 100.0              # Hz, joint_states and simulation step
    time_constant: 0.1       # s; first_order: 99 % of a step after 4.61 tau (0.46 s)
    response: 'first_order'  # or 'second_order' (critically damped, 99 % after 6.64 tau)
    # initial_positions: [...]  # joint order; unset: the robot's home posture
    noise_std: 0.0           # sensor noise on joint_states (rad, m for bimanual_hands)
    command_timeout: 1.0     # s without joint_command before holding (0: never)
    seed: 0
    frame_id: 'world'
    end_effector_decimation: 1
