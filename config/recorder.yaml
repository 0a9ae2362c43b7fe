# recorder defaults (any node name: `/**`). See README.md, section "Nodes".
/**:
  ros__parameters:
    dataset_path: dataset.npz
    joints: []
    min_interval: 0.0
    flush_interval: 0.1
    max_age: 1.0
