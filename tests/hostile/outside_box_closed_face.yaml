# UNSAFE because outside_box is the CLOSED complement of the open box: U = {x1 <= -2 or x1 >= 1}
#   contains the face x1 = 1 of X0 = [0, 1] x [-0.5, 0.5].
# Mechanism: the face x1 = 1 of X0 is unsafe at time 0 (a reading of outside_box as open would
#   call the model safe: x' = -x moves everything away from the face).
# Witness: x0 = (1, 0) in X0 and in U at t = 0.
symbarrier: 1
name: outside_box_closed_face
states: [x1, x2]
dynamics: {x1: -x1, x2: -x2}
sets:
  initial: {box: {x1: [0, 1], x2: [-0.5, 0.5]}}
  unsafe: {outside_box: {x1: [-2, 1]}}
  domain: {box: {x1: [-2, 2], x2: [-2, 2]}}
synthesis:   # cheap settings: the corpus runs in `make test`
  seed_traces: 20
  horizon: 5.0
  max_iterations: 3
  verifier_budget: {max_boxes: 30000, seconds: 60.0}   # boxes, not seconds, bind: deterministic
