# u = 2.5 (tanh(1000 x2 - 299) - tanh(1000 x2 - 301)): about 3.8 for |x2 - 0.3| < 0.001, about 0
# elsewhere (see ../net_bump_tanh.yaml).
symbarrier-network: 1
inputs: [x1, x2]
outputs: [u]
layers:
  - {weights: [[0.0, 1000.0], [0.0, 1000.0]], bias: [-299.0, -301.0], activation: tansig}
  - {weights: [[2.5, -2.5]], bias: [0.0], activation: purelin}
