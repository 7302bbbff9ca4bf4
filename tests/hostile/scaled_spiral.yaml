# UNSAFE: badly scaled states (x1 ~ 1e4, x2 ~ 1e-4) with a slowly growing spiral.
# Mechanism: in z1 = x1/1e4, z2 = x2/1e-4 the loop is z' = [[-0.1, 1], [-1, 0.105]] z, with
#   eigenvalues 0.0025 +- 0.9950i: an unstable spiral (growth 0.25 %/s).  In x the matrix has
#   entries 1e8 and 1e-8 next to 0.1.
# Witness: x0 = (1000, 0) in X0 (z0 = (0.1, 0)); the amplitude grows by e^(0.0025 t) and the
#   trajectory is in U (|x1| >= 1e4 or |x2| >= 1e-4) at t = t_hit in witnesses.yaml.
symbarrier: 1
name: scaled_spiral
states: [x1, x2]
dynamics:
  x1: -0.1*x1 + 1e8*x2
  x2: -1e-8*x1 + 0.105*x2
sets:
  initial: {box: {x1: [-1000, 1000], x2: [-1e-5, 1e-5]}}
  unsafe: {outside_box: {x1: [-1e4, 1e4], x2: [-1e-4, 1e-4]}}
  domain: {box: {x1: [-1e4, 1e4], x2: [-1e-4, 1e-4]}}
synthesis:   # cheap settings: the corpus runs in `make test`
  seed_traces: 20
  horizon: 5.0
  max_iterations: 3
  verifier_budget: {max_boxes: 30000, seconds: 60.0}   # boxes, not seconds, bind: deterministic
