# UNSAFE: a long excursion on a razor-thin strip.  x' = -x everywhere except on the strip
#   |x2| << 1e-9 around the invariant line x2 = 0, where x1' = 1e-3 x1.
# Mechanism: x1' = -x1 + 1.001 x1 exp(-(x2/1e-9)^2), x2' = -x2.  Traces (5 s) from random states
#   never get within 1e-9 of x2 = 0, so they all look like x' = -x and the LP proposes
#   W ~ x1^2 + x2^2; only the verifier can find the strip, where grad W . f = +0.002 x1^2.
# Witness: x0 = (0.4, 0) in X0 (x2 stays exactly 0); x1 = 0.4 e^(1e-3 t) passes 2 at
#   t = 1609; at t = 1800, x1 = 2.42 (in U).
symbarrier: 1
name: razor_strip
states: [x1, x2]
dynamics:
  x1: -x1 + 1.001*x1*exp(-(x2/1e-9)^2)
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
