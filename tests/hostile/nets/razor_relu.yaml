# u = 3.5 (r(1e6 x2 + 1) - 2 r(1e6 x2) + r(1e6 x2 - 1)), r = relu: a tent of height 3.5 at
# x2 = 0 with support |x2| < 1e-6 (see ../net_razor_relu.yaml).
symbarrier-network: 1
inputs: [x1, x2]
outputs: [u]
layers:
  - {weights: [[0.0, 1.0e6], [0.0, 1.0e6], [0.0, 1.0e6]], bias: [1.0, 0.0, -1.0],
     activation: relu}
  - {weights: [[3.5, -7.0, 3.5]], bias: [0.0], activation: purelin}
