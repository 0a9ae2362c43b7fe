# model defaults (any node name: `/**`). See README.md, section "Nodes".
/**:
  ros__parameters:
    dataset_path: dataset.npz
    model_path: model.npz
    latent_dim: 2
    init: pca
    max_iter: 500
    seed: 0
    template_prior: false
    sequence_length: 0
    sparse: auto
    n_inducing: 100
    warm_start: true
    encoder: gp
    max_variance: 0.5
    variance_relative: true
    command_format: joint_state
    trajectory_time: 0.1
    latent_frame: latent
    map_cells: 100
    map_margin: 0.5
    threads: 1
    joint_states_depth: 100
