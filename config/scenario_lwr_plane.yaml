# The LWR plane task (thesis 5.5.3): keyframe postures with the flange on a plane at a
# fixed orientation, a 2-D GPLVM, TD(0) reaching around an obstacle on the plane.
sim_driver:
  ros__parameters:
    robot: lwr
    rate: 100.0
    time_constant: 0.02
    noise_std: 0.0
    command_timeout: 1.0
demonstrator:
  ros__parameters:
    task: lwr_plane
recorder:
  ros__parameters:
    dataset_path: lwr_plane_dataset.npz
model:
  ros__parameters:
    dataset_path: lwr_plane_dataset.npz
    model_path: lwr_plane_model.npz
    latent_dim: 2
    init: pca
    max_iter: 300
    encoder: gp
    max_variance: 0.5
policy:
  ros__parameters:
    model_path: lwr_plane_model.npz
    mode: td0
    task: lwr_plane
    value_path: lwr_plane_value.npz
    rate: 20.0
    max_variance: 0.5
    episodes: 400
    steps: 400
    trials: 4
demo:
  ros__parameters:
    keyframes: 100
    starts: 5
