# UNSAFE: a network whose input preprocessing (gain 1000) and weights (1000) give a 1e6 slope:
#   u ~ 4 on |x2 - 0.3| < 5e-6 only.
# Mechanism: x1' = -x1 + u, x2' = 0: on that band x1 tends to 4 > 2 (U: outside the box).
# Witness: x0 = (0, 0.3) in X0 (u = 3.9998); x1 = u (1 - e^-t); at t = 3, x1 = 3.80 (in U).
symbarrier: 1
name: net_gain_hidden
states: [x1, x2]
inputs: [u]
dynamics: {x1: -x1 + u, x2: 0}
controller: {network: nets/gain_hidden.yaml}
sets:
  initial: {ball: {center: [0, 0], radius: 0.5}}
  unsafe: {outside_box: {x1: [-2, 2], x2: [-2, 2]}}
  domain: {box: {x1: [-2, 2], x2: [-2, 2]}}
synthesis:   # cheap settings: the corpus runs in `make test`
  seed_traces: 20
  horizon: 5.0
  max_iterations: 3
  verifier_budget: {max_boxes: 30000, seconds: 60.0}   # boxes, not seconds, bind: deterministic
