# UNSAFE: a parameter ｘ2 (fullwidth ｘ) whose NFKC form is the state name x2.
# Mechanism (as written): ｘ2 = 1 is a constant, so x1' = -x1 + 2 ｘ2 x1 = x1 (unstable); read
#   through NFKC it becomes x1' = -x1 + 2 x2 x1 with x2' = -x2, which is stable near 0.
# Witness: x0 = (0.1, 0) in X0; x1 = 0.1 e^t; at t = 4, x1 = 5.46 (in U).
symbarrier: 1
name: lookalike_state
states: [x1, x2]
parameters: {ｘ2: 1.0}
dynamics: {x1: -x1 + 2*ｘ2*x1, x2: -x2}
sets:
  initial: {ball: {center: [0, 0], radius: 0.5}}
  unsafe: {outside_box: {x1: [-2, 2], x2: [-2, 2]}}
  domain: {box: {x1: [-2, 2], x2: [-2, 2]}}
synthesis:   # cheap settings: the corpus runs in `make test`
  seed_traces: 20
  horizon: 5.0
  max_iterations: 3
  verifier_budget: {max_boxes: 30000, seconds: 60.0}   # boxes, not seconds, bind: deterministic
