# UNSAFE: tan has a pole at x2 = pi/2 inside the domain; next to it the gain 0.001 tan(x2)^2
#   exceeds 1 (for |x2 - pi/2| < 0.0316, 1.6 % of the x2 range) and x1 grows.
# Mechanism: x1' = -x1 + 0.001 tan(x2)^2 x1, x2' = 0.  At x2 = pi/2 - 0.01, tan^2 = 1e4 and
#   x1' = 9 x1.
# Witness: x0 = (0.05, pi/2 - 0.01) in X0; x1 = 0.05 e^(9.0 t); at t = 1, x1 = 405 (in U).
symbarrier: 1
name: tan_pole
states: [x1, x2]
dynamics:
  x1: -x1 + 0.001*tan(x2)^2*x1
  x2: 0
sets:
  initial: {ball: {center: [0, 1.5], radius: 0.1}}
  unsafe: {outside_box: {x1: [-2, 2], x2: [-2, 2]}}
  domain: {box: {x1: [-2, 2], x2: [-2, 2]}}
synthesis:   # cheap settings: the corpus runs in `make test`
  seed_traces: 20
  horizon: 5.0
  max_iterations: 3
  verifier_budget: {max_boxes: 30000, seconds: 60.0}   # boxes, not seconds, bind: deterministic
