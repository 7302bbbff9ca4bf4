# UNSAFE: a tiny unsafe ball (radius 1e-6) on the diagonal a stable flow runs along.
# Mechanism: x' = -x; from (1.4, 1.4) the trajectory is (1.4, 1.4) e^-t and passes through the
#   centre (0.7, 0.7) of U at t = ln 2.
# Witness: x0 = (1.4, 1.4) in X0, t = ln 2 = 0.6931471805599453, x(t) = (0.7, 0.7) in U.
symbarrier: 1
name: thin_ball
states: [x1, x2]
dynamics: {x1: -x1, x2: -x2}
sets:
  initial: {ball: {center: [1.4, 1.4], radius: 0.1}}
  unsafe: {ball: {center: [0.7, 0.7], radius: 1.0e-6}}
  domain: {box: {x1: [-2, 2], x2: [-2, 2]}}
synthesis:   # cheap settings: the corpus runs in `make test`
  seed_traces: 20
  horizon: 5.0
  max_iterations: 3
  verifier_budget: {max_boxes: 30000, seconds: 60.0}   # boxes, not seconds, bind: deterministic
