# A spot detector: layer 1 has four tanh half-planes |x2 - 0.3| < 0.005, |x3 + 0.2| < 0.005
# (slope 1000), layer 2 is a tanh AND gate, layer 3 maps it to u ~ 5 inside the spot, ~ 0
# outside (see ../net_spot_3d.yaml).
symbarrier-network: 1
inputs: [x1, x2, x3]
outputs: [u]
layers:
  - weights: [[0.0, 1000.0, 0.0], [0.0, -1000.0, 0.0], [0.0, 0.0, 1000.0], [0.0, 0.0, -1000.0]]
    bias: [-295.0, 305.0, 205.0, -195.0]
    activation: tansig
  - {weights: [[5.0, 5.0, 5.0, 5.0]], bias: [-17.5], activation: tansig}
  - {weights: [[2.5]], bias: [2.5], activation: purelin}
