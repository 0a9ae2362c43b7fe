# policy defaults (any node name: `/**`). See README.md, section "Nodes".
/**:
  ros__parameters:
    model_path: model.npz
    mode: dmp
    rate: 20.0
    tau: 1.0
    duration: 2.0
    demo_index: 0
    goal_tolerance: 0.02
    timeout: 0.0
    reach_fraction: 0.5
    closed_loop: false  # true: the thesis Fig. 5.6 loop; measured 0/5 vs 4/5 (README, policy)
    task: bimanual_arms
    value_path: value.npz
    max_variance: 0.5
    variance_relative: true
    encoder: gp
    model_status_topic: model/status
    threads: 1
    trigger: timer
    episodes: 5000
    steps: 1000
    trials: 1
    seed: 0
    tracking: perfect
