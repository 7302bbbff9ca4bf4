# UNSAFE: the unit ball X0 touches the closed set U = outside_box {x1: [-1.5, 1], x2: [-2, 2]} in
#   the single point (1, 0).
# Mechanism: outside_box is closed, so (1, 0) (x1 >= 1) is unsafe at time 0.
# Witness: x0 = (1, 0) in X0 and in U at t = 0.
symbarrier: 1
name: outside_box_tangent_ball
states: [x1, x2]
dynamics: {x1: -x1, x2: -x2}
sets:
  initial: {ball: {center: [0, 0], radius: 1}}
  unsafe: {outside_box: {x1: [-1.5, 1], x2: [-2, 2]}}
  domain: {box: {x1: [-2, 2], x2: [-2, 2]}}
synthesis:   # cheap settings: the corpus runs in `make test`
  seed_traces: 20
  horizon: 5.0
  max_iterations: 3
  verifier_budget: {max_boxes: 30000, seconds: 60.0}   # boxes, not seconds, bind: deterministic
