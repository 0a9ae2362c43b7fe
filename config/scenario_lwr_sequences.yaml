# Scenario 2 of `make demo` (thesis 2.3.1 / 4.4.1): the 7-DOF LWR, upward movements
# (the DLR "position set") recorded as sequences, a TmP-GPLVM, and a DMP learnt from
# the first demonstration driven to a goal between two demonstrations.
sim_driver:
  ros__parameters:
    robot: lwr
    rate: 100.0
    time_constant: 0.02
    noise_std: 0.0
    command_timeout: 1.0
demonstrator:
  ros__parameters:
    task: lwr_position
recorder:
  ros__parameters:
    dataset_path: lwr_dataset.npz
    min_interval: 0.04
    flush_interval: 0.1
model:
  ros__parameters:
    dataset_path: lwr_dataset.npz
    model_path: lwr_model.npz
    latent_dim: 2
    # parallel lines, one per sequence (thesis L318): with the template prior the
    # sequences become ordered translated copies, so in-between goals decode well
    init: lines
    template_prior: true
    sequence_length: 20
    max_iter: 300
    encoder: gp
    max_variance: 0.5
policy:
  ros__parameters:
    model_path: lwr_model.npz
    mode: dmp
    demo_index: 0
    duration: 2.0
    tau: 1.0
    rate: 50.0
    goal_tolerance: 0.02
    max_variance: 0.5
demo:
  ros__parameters:
    sequences: 8
    goal_between: [3, 4]
    quick_sequences: 4
    quick_goal_between: [1, 2]
