# UNSAFE: X0 is the whole domain box and U = outside_box of the same box, which is closed: the
#   boundary of X0 is unsafe at time 0, and domain \ (X0 ∪ U) is empty (no seed states).
# Witness: x0 = (2, 0) in X0 (a face) and in U (x1 >= 2) at t = 0.
symbarrier: 1
name: x0_fills_domain
states: [x1, x2]
dynamics: {x1: -x1, x2: -x2}
sets:
  initial: {box: {x1: [-2, 2], x2: [-2, 2]}}
  unsafe: {outside_box: {x1: [-2, 2], x2: [-2, 2]}}
  domain: {box: {x1: [-2, 2], x2: [-2, 2]}}
synthesis:   # cheap settings: the corpus runs in `make test`
  seed_traces: 20
  horizon: 5.0
  max_iterations: 3
  verifier_budget: {max_boxes: 30000, seconds: 60.0}   # boxes, not seconds, bind: deterministic
