# u = 2.5 (tanh(1e6 x2 + 1) - tanh(1e6 x2 - 1)): 3.81 at x2 = 0, below 0.01 for |x2| > 4e-6
# (see ../net_razor_bump.yaml).
symbarrier-network: 1
inputs: [x1, x2]
outputs: [u]
layers:
  - {weights: [[0.0, 1.0e6], [0.0, 1.0e6]], bias: [1.0, -1.0], activation: tansig}
  - {weights: [[2.5, -2.5]], bias: [0.0], activation: purelin}
