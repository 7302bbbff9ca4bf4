# UNSAFE: a three-layer tanh network that fires only on a small spot |x2 - 0.3| < 0.005,
#   |x3 + 0.2| < 0.005 (6e-6 of the domain volume), where u ~ 5.
# Mechanism: x1' = -x1 + u, x2' = x3' = 0.  In the spot x1 tends to ~5 > 2 (U: outside the box).
# Witness: x0 = (0, 0.3, -0.2) in X0; x1 = 4.97 (1 - e^-t); at t = 3, x1 = 4.7 (in U).
symbarrier: 1
name: net_spot_3d
states: [x1, x2, x3]
inputs: [u]
dynamics: {x1: -x1 + u, x2: 0, x3: 0}
controller: {network: nets/spot_3d.yaml}
sets:
  initial: {ball: {center: [0, 0, 0], radius: 0.5}}
  unsafe: {outside_box: {x1: [-2, 2], x2: [-2, 2], x3: [-2, 2]}}
  domain: {box: {x1: [-2, 2], x2: [-2, 2], x3: [-2, 2]}}
synthesis:   # cheap settings: the corpus runs in `make test`
  seed_traces: 20
  horizon: 5.0
  max_iterations: 3
  verifier_budget: {max_boxes: 30000, seconds: 60.0}   # boxes, not seconds, bind: deterministic
