# Reads the model outputs y1 = 1000 x2 and y2 = x1 (see ../net_razor_logsig_softplus.yaml).
# Layer 1 (logsig, slope 1000 on y1, i.e. 1e6 on x2): s1 = logsig(1000 y1 + 4),
# s2 = logsig(1000 y1 - 4);
# s1 - s2 is about 0.96 for |x2| < 1e-6 and about 0 for |x2| > 1e-5.  Layer 2 (softplus):
# p = softplus(20 (s1 - s2) - 10), which is ~9.2 on the bump and ~4.5e-5 off it.  Output
# u = 0.5 p: about 4.6 at x2 = 0.
symbarrier-network: 1
inputs: [y1, y2]
outputs: [u]
layers:
  - {weights: [[1000.0, 0.0], [1000.0, 0.0]], bias: [4.0, -4.0], activation: logsig}
  - {weights: [[20.0, -20.0]], bias: [-10.0], activation: softplus}
  - {weights: [[0.5]], bias: [0.0], activation: purelin}
