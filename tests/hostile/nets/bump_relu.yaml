# u = 4 (r(1000 (x2 - 0.299)) - 2 r(1000 (x2 - 0.3)) + r(1000 (x2 - 0.301))), r = relu: a tent of
# height 4 at x2 = 0.3 and support [0.299, 0.301] (see ../net_bump_relu.yaml).
symbarrier-network: 1
inputs: [x1, x2]
outputs: [u]
layers:
  - {weights: [[0.0, 1000.0], [0.0, 1000.0], [0.0, 1000.0]], bias: [-299.0, -300.0, -301.0],
     activation: relu}
  - {weights: [[4.0, -8.0, 4.0]], bias: [0.0], activation: purelin}
