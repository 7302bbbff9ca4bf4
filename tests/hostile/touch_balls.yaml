# UNSAFE: X0 and U are closed balls that touch in exactly one point, (1, 0).
# Mechanism: the shared point is unsafe at time 0, whatever the (stable) flow does; a sampling
#   precheck never draws it.  No continuous W can have W < l and W > l at the same point.
# Witness: x0 = (1, 0) in X0 (|x0| = 1) and in U (|x0 - (2, 0)| = 1) at t = 0.
symbarrier: 1
name: touch_balls
states: [x1, x2]
dynamics: {x1: -x1, x2: -x2}
sets:
  initial: {ball: {center: [0, 0], radius: 1}}
  unsafe: {ball: {center: [2, 0], radius: 1}}
  domain: {box: {x1: [-2, 2], x2: [-2, 2]}}
synthesis:   # cheap settings: the corpus runs in `make test`
  seed_traces: 20
  horizon: 5.0
  max_iterations: 3
  verifier_budget: {max_boxes: 30000, seconds: 60.0}   # boxes, not seconds, bind: deterministic
