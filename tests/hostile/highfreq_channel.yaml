# UNSAFE: a high-frequency term sin(1000 x2)^2 opens escape channels of width ~1e-3 in x2.
# Mechanism: x1' = x1 (-1e-3 + 2e-3 sin(1000 x2)^2), x2' = 0.  The rate averages to 0 over x2 but
#   is +1e-3 on x2 = pi/2000 + k pi/1000, where x1 grows without bound.
# Witness: x0 = (0.4, pi/2000) in X0; x1 = 0.4 e^(1e-3 t) passes 2 at t = 1609; at t = 1800,
#   x1 = 2.42 (in U).
symbarrier: 1
name: highfreq_channel
states: [x1, x2]
dynamics:
  x1: x1*(-1e-3 + 2e-3*sin(1000*x2)^2)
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
