# UNSAFE: X0 and U are closed boxes sharing the face x1 = 1 (|x2| <= 0.5).
# Mechanism: every point of the shared face is unsafe at time 0 (measure zero: never sampled).
# Witness: x0 = (1, 0) in X0 and in U at t = 0.
symbarrier: 1
name: touch_faces
states: [x1, x2]
dynamics: {x1: -x1, x2: -x2}
sets:
  initial: {box: {x1: [0, 1], x2: [-0.5, 0.5]}}
  unsafe: {box: {x1: [1, 1.5], x2: [-0.5, 0.5]}}
  domain: {box: {x1: [-2, 2], x2: [-2, 2]}}
synthesis:   # cheap settings: the corpus runs in `make test`
  seed_traces: 20
  horizon: 5.0
  max_iterations: 3
  verifier_budget: {max_boxes: 30000, seconds: 60.0}   # boxes, not seconds, bind: deterministic
