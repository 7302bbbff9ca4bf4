symbarrier-batch: 1
name: batch_small
description: three small fast models x two seeds, with few seed traces (tests/test_batch.py)
models:
  - ../../models/dubins/dubins_tanh_expr.yaml
  - ../../models/dubins/dubins_small_net.yaml
  - ../../models/examples/polynomial_balls.yaml
seeds: {range: [0, 2]}
options:
  - {seed_traces: 12}
timeout: 300
