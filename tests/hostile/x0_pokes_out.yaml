# UNSAFE: X0 = {x1^2 <= 0.25} is a strip unbounded in x2; it pokes out of the domain
#   (|x2| <= 2) and meets U = {x2 >= 2.5} outside it.
# Witness: x0 = (0, 3) in X0 and in U at t = 0.
symbarrier: 1
name: x0_pokes_out
states: [x1, x2]
dynamics: {x1: -x1, x2: -x2}
sets:
  initial: {inequalities: ["x1^2 <= 0.25"]}
  unsafe: {inequalities: ["x2 >= 2.5"]}
  domain: {box: {x1: [-2, 2], x2: [-2, 2]}}
synthesis:   # cheap settings: the corpus runs in `make test`
  seed_traces: 20
  horizon: 5.0
  max_iterations: 3
  verifier_budget: {max_boxes: 30000, seconds: 60.0}   # boxes, not seconds, bind: deterministic
