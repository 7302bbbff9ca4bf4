# UNSAFE: X0 = [0, 1]^2 and the unbounded half-plane U = {x1 + x2 >= 2} meet in one corner, (1, 1).
# Mechanism: the corner is unsafe at time 0; U has no bounding box.
# Witness: x0 = (1, 1) in X0 and in U (1 + 1 = 2) at t = 0.
symbarrier: 1
name: touch_corner_halfplane
states: [x1, x2]
dynamics: {x1: -x1, x2: -x2}
sets:
  initial: {box: {x1: [0, 1], x2: [0, 1]}}
  unsafe: {inequalities: ["x1 + x2 >= 2"]}
  domain: {box: {x1: [-2, 2], x2: [-2, 2]}}
synthesis:   # cheap settings: the corpus runs in `make test`
  seed_traces: 20
  horizon: 5.0
  max_iterations: 3
  verifier_budget: {max_boxes: 30000, seconds: 60.0}   # boxes, not seconds, bind: deterministic
