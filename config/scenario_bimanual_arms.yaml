# Scenario 1 of `make demo` (thesis 5.5.2): two planar 2-link arms, hands 0.1 m apart.
# The demonstrator teaches keyframe postures through the recorder, the model fits a
# 2-D GPLVM, the policy trains TD(0) in simulation and runs from random starts.
# One file for every node of the scenario: each node reads its own section.
# Paths are relative to the working directory (the demo overrides them with -p).
sim_driver:
  ros__parameters:
    robot: bimanual_arms
    rate: 100.0
    time_constant: 0.02
    noise_std: 0.0
    command_timeout: 1.0
demonstrator:
  ros__parameters:
    task: bimanual_arms
recorder:
  ros__parameters:
    dataset_path: bimanual_arms_dataset.npz
    min_interval: 0.0
    flush_interval: 0.1
model:
  ros__parameters:
    dataset_path: bimanual_arms_dataset.npz
    model_path: bimanual_arms_model.npz
    latent_dim: 2
    init: pca
    max_iter: 300
    encoder: gp
    max_variance: 0.5
    warm_start: true
policy:
  ros__parameters:
    model_path: bimanual_arms_model.npz
    mode: td0
    task: bimanual_arms
    value_path: bimanual_arms_value.npz
    # one TD(0) step (dt = 0.05 s of the task) per tick; 100 Hz runs the thesis's
    # 1000-step episodes in 10 s
    rate: 100.0
    timeout: 12.0
    max_variance: 0.5
    episodes: 1000
    steps: 500
    trials: 4
    seed: 0
# Settings of the demo itself (not a node): number of keyframes taught, starts run.
demo:
  ros__parameters:
    keyframes: 123
    starts: 5
    quick_keyframes: 40
    quick_starts: 2
    quick_episodes: 40
    quick_steps: 100
    quick_timeout: 6.0
