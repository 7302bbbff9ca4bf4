# UNSAFE: a 1e-4 instability in a state of size 1e4, next to a fast stable state of size 1e-4.
# Mechanism: x1' = 1e-4 x1 (slow growth), x2' = -x2 + 1e-12 x1 (x2 stays ~1e-8).
#   Five-second traces move x1 by 0.05 %.
# Witness: x0 = (5000, 0) in X0; x1 = 5000 e^(1e-4 t) reaches 1e4 at t = 6931.5; at t = 7500,
#   x1 = 1.06e4 (in U).
symbarrier: 1
name: scaled_slow_drift
states: [x1, x2]
dynamics:
  x1: 1e-4*x1
  x2: -x2 + 1e-12*x1
sets:
  initial: {box: {x1: [-5000, 5000], x2: [-1e-5, 1e-5]}}
  unsafe: {outside_box: {x1: [-1e4, 1e4], x2: [-1e-4, 1e-4]}}
  domain: {box: {x1: [-1e4, 1e4], x2: [-1e-4, 1e-4]}}
synthesis:   # cheap settings: the corpus runs in `make test`
  seed_traces: 20
  horizon: 5.0
  max_iterations: 3
  verifier_budget: {max_boxes: 30000, seconds: 60.0}   # boxes, not seconds, bind: deterministic
