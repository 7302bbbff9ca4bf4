# UNSAFE: an abs/min/max tent of half-width 1e-9 on the attracting line x2 = 0; elsewhere the
#   flow is x' = -x, so traces never see it and only the verifier can find it.
# Mechanism: x1' = -x1 + 3 min(1, max(0, 1 - 1e9 |x2|)), x2' = -x2: on x2 = 0 x1 tends to 3 > 2.
# Witness: x0 = (0, 0) in X0 (x2 stays 0); x1 = 3 (1 - e^-t); at t = 3, x1 = 2.85 (in U).
symbarrier: 1
name: razor_tent_attracting
states: [x1, x2]
dynamics:
  x1: -x1 + 3*min(1, max(0, 1 - 1e9*abs(x2)))
  x2: -x2
sets:
  initial: {ball: {center: [0, 0], radius: 0.5}}
  unsafe: {outside_box: {x1: [-2, 2], x2: [-2, 2]}}
  domain: {box: {x1: [-2, 2], x2: [-2, 2]}}
synthesis:   # cheap settings: the corpus runs in `make test`
  seed_traces: 20
  horizon: 5.0
  max_iterations: 3
  verifier_budget: {max_boxes: 30000, seconds: 60.0}   # boxes, not seconds, bind: deterministic
