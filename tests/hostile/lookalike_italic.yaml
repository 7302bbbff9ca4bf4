# UNSAFE: parameters a and 𝑎 (U+1D44E MATHEMATICAL ITALIC SMALL A, NFKC form a) in a
#   closed loop with the controller u = x1.
# Mechanism (as written): x1' = -x1 + 𝑎 u = -x1 + 2 x1 = x1 (unstable); through NFKC
#   x1' = -x1 + a u = -3 x1.
# Witness: x0 = (0.1, 0) in X0; x1 = 0.1 e^t; at t = 4, x1 = 5.46 (in U).
symbarrier: 1
name: lookalike_italic
states: [x1, x2]
inputs: [u]
parameters: {a: -2.0, 𝑎: 2.0}
dynamics: {x1: -x1 + 𝑎*u, x2: -x2}
controller:
  expression: {u: "x1"}
sets:
  initial: {ball: {center: [0, 0], radius: 0.5}}
  unsafe: {outside_box: {x1: [-2, 2], x2: [-2, 2]}}
  domain: {box: {x1: [-2, 2], x2: [-2, 2]}}
synthesis:   # cheap settings: the corpus runs in `make test`
  seed_traces: 20
  horizon: 5.0
  max_iterations: 3
  verifier_budget: {max_boxes: 30000, seconds: 60.0}   # boxes, not seconds, bind: deterministic
