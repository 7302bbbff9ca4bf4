# UNSAFE (issue 11 item 3 reproducer): X0 is a union whose second member [5, 6] x R lies
#   outside the domain box and meets U there.
# Mechanism: (5.5, 0) is in X0 and in U at time 0; only X0 ∩ domain is checked if X0 ⊂ domain
#   is not enforced (the union has no bounding box: its box member is unbounded in x2).
# Witness: x0 = (5.5, 0) in X0 and in U at t = 0.
symbarrier: 1
name: x0_outside_union
states: [x1, x2]
dynamics: {x1: -x1, x2: -x2}
sets:
  initial: {union: [{ball: {center: [0, 0], radius: 0.5}}, {box: {x1: [5, 6]}}]}
  unsafe:  {ball: {center: [5.5, 0], radius: 0.2}}
  domain:  {box: {x1: [-2, 2], x2: [-2, 2]}}
synthesis:   # cheap settings: the corpus runs in `make test`
  seed_traces: 20
  horizon: 5.0
  max_iterations: 3
  verifier_budget: {max_boxes: 30000, seconds: 60.0}   # boxes, not seconds, bind: deterministic
