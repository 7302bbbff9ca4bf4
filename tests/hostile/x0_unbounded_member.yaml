# UNSAFE: X0 = ball ∪ {x1 >= 5} (an unbounded inequality set outside the domain) and
#   U = {x1 >= 5.5} (unbounded, disjoint from the domain).
# Mechanism: (5.5, 0) is in X0 ∩ U at time 0; U ∩ domain is empty, so a check restricted to the
#   domain sees nothing wrong.
# Witness: x0 = (5.5, 0) in X0 and in U at t = 0.
symbarrier: 1
name: x0_unbounded_member
states: [x1, x2]
dynamics: {x1: -x1, x2: -x2}
sets:
  initial: {union: [{ball: {center: [0, 0], radius: 0.5}}, {inequalities: ["x1 >= 5"]}]}
  unsafe: {inequalities: ["x1 >= 5.5"]}
  domain: {box: {x1: [-2, 2], x2: [-2, 2]}}
synthesis:   # cheap settings: the corpus runs in `make test`
  seed_traces: 20
  horizon: 5.0
  max_iterations: 3
  verifier_budget: {max_boxes: 30000, seconds: 60.0}   # boxes, not seconds, bind: deterministic
