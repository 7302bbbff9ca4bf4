# The preprocessing hides a slope of 1e6: y2' = (x2 - 0.25) * 1000, then tanh(1000 y2' + b).
# u = 2 (tanh(1e6 (x2 - 0.3) + 5) - tanh(1e6 (x2 - 0.3) - 5)): about 4 for |x2 - 0.3| < 5e-6,
# about 0 elsewhere (see ../net_gain_hidden.yaml).
symbarrier-network: 1
inputs: [x1, x2]
outputs: [u]
input_offset: [0.0, 0.25]
input_gain: [1.0, 1000.0]
layers:
  - {weights: [[0.0, 1000.0], [0.0, 1000.0]], bias: [-49995.0, -50005.0], activation: tanh}
  - {weights: [[2.0, -2.0]], bias: [0.0], activation: linear}
output_gain: [1.0]
output_offset: [0.0]
