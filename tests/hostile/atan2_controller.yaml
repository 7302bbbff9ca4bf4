# UNSAFE: a controller with an atan2 branch cut inside the domain (on x2 = 0.3, x1 < 1).
# Mechanism: u = exp(atan2(x2 - 0.3, x1 - 1) - pi) is 1 on the cut and just above it, and
#   exp(-2 pi) just below it.  x2' = 0.3 - x2 makes x2 = 0.3 invariant, and there
#   x1' = -x1 + 1.001 x1 u = 1e-3 x1: x1 < 0 drifts to the face x1 = -2.
# Witness: x0 = (-0.3, 0.3) in X0 (0.3 - 0.3 = +0.0, so atan2 = pi exactly); x1 = -0.3 e^(1e-3 t)
#   reaches -2 at t = 1897; at t = 2100, x1 = -2.44 (in U).
symbarrier: 1
name: atan2_controller
states: [x1, x2]
inputs: [u]
dynamics:
  x1: -x1 + 1.001*x1*u
  x2: 0.3 - x2
controller:
  expression: {u: "exp(atan2(x2 - 0.3, x1 - 1) - pi)"}
sets:
  initial: {ball: {center: [0, 0], radius: 0.5}}
  unsafe: {outside_box: {x1: [-2, 2], x2: [-2, 2]}}
  domain: {box: {x1: [-2, 2], x2: [-2, 2]}}
synthesis:   # cheap settings: the corpus runs in `make test`
  seed_traces: 20
  horizon: 5.0
  max_iterations: 3
  verifier_budget: {max_boxes: 30000, seconds: 60.0}   # boxes, not seconds, bind: deterministic
