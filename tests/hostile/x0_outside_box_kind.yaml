# UNSAFE: X0 given as an outside_box, {x1 <= -3 or x1 >= 2.5}, which lies entirely outside the
#   domain box |x1|, |x2| <= 2 (it has no bounding box, so a bounding-box test does not see it)
#   and meets U = ball((3, 0), 0.2) there.
# Mechanism: (3, 0) is in X0 and in U at time 0; X0 ∩ domain is empty, so every check that
#   is restricted to the domain holds vacuously.
# Witness: x0 = (3, 0) in X0 and in U at t = 0.
symbarrier: 1
name: x0_outside_box_kind
states: [x1, x2]
dynamics: {x1: -x1, x2: -x2}
sets:
  initial: {outside_box: {x1: [-3, 2.5]}}
  unsafe: {ball: {center: [3, 0], radius: 0.2}}
  domain: {box: {x1: [-2, 2], x2: [-2, 2]}}
synthesis:   # cheap settings: the corpus runs in `make test`
  seed_traces: 20
  horizon: 5.0
  max_iterations: 3
  verifier_budget: {max_boxes: 30000, seconds: 60.0}   # boxes, not seconds, bind: deterministic
