# UNSAFE: a relu network whose bad tent (support |x2| < 1e-6) sits on the invariant,
#   attracting line x2 = 0 of an otherwise contracting loop; the relu kinks must be bounded
#   with the generalised gradient [0, 1], never a one-sided derivative.
# Mechanism: x1' = -x1 + u, x2' = -x2.  Off the tent u = 0 and the loop is x' = -x; on x2 = 0,
#   u = 3.5 > 2 and x1 crosses the face x1 = 2 (U is outside the box).
# Witness: x0 = (0, 0) in X0 (x2 stays 0); x1 = 3.5 (1 - e^-t); at t = 3, x1 = 3.33 (in U).
symbarrier: 1
name: net_razor_relu
states: [x1, x2]
inputs: [u]
dynamics: {x1: -x1 + u, x2: -x2}
controller: {network: nets/razor_relu.yaml}
sets:
  initial: {ball: {center: [0, 0], radius: 0.5}}
  unsafe: {outside_box: {x1: [-2, 2], x2: [-2, 2]}}
  domain: {box: {x1: [-2, 2], x2: [-2, 2]}}
synthesis:   # cheap settings: the corpus runs in `make test`
  seed_traces: 20
  horizon: 5.0
  max_iterations: 3
  verifier_budget: {max_boxes: 30000, seconds: 60.0}   # boxes, not seconds, bind: deterministic
