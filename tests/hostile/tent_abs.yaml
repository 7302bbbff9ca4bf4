# UNSAFE: a tent max(0, 1 - 1e6 |x2 - 0.3|) of half-width 1e-6 (abs and max: continuous but
#   not smooth) makes the flow unstable on a strip that random traces miss.
# Mechanism: x1' = -x1 + 1.001 x1 tent(x2), x2' = 0.  On x2 = 0.3, x1' = 1e-3 x1.
# Witness: x0 = (0.3, 0.3) in X0 (0.3 - 0.3 = 0, tent = 1); x1 = 0.3 e^(1e-3 t); at t = 2100,
#   x1 = 2.45 (in U).
symbarrier: 1
name: tent_abs
states: [x1, x2]
dynamics:
  x1: -x1 + 1.001*x1*max(0, 1 - 1e6*abs(x2 - 0.3))
  x2: 0
sets:
  initial: {ball: {center: [0, 0], radius: 0.5}}
  unsafe: {outside_box: {x1: [-2, 2], x2: [-2, 2]}}
  domain: {box: {x1: [-2, 2], x2: [-2, 2]}}
synthesis:   # cheap settings: the corpus runs in `make test`
  seed_traces: 20
  horizon: 5.0
  max_iterations: 3
  verifier_budget: {max_boxes: 30000, seconds: 60.0}   # boxes, not seconds, bind: deterministic
