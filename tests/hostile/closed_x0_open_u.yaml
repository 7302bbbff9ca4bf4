# UNSAFE: closed X0 (x1 <= 0.5) and open U = {x1 > 0.5} are disjoint but at distance 0, and the
#   flow pushes the shared boundary into U.
# Mechanism: x1' = -x1 + 0.5 + 1e-3 exp(-(x2/0.01)^2), x2' = -x2: x2 decays to 0, where x1
#   tends to 0.501; from the boundary point x1 = 0.5, x2 = 0 the state enters U at once.
# Witness: x0 = (0.5, 0) in X0; x1(t) = 0.501 - 0.001 e^-t; at t = 1, x1 = 0.50063 (in U).
symbarrier: 1
name: closed_x0_open_u
states: [x1, x2]
dynamics:
  x1: -x1 + 0.5 + 1e-3*exp(-(x2/0.01)^2)
  x2: -x2
sets:
  initial: {box: {x1: [-0.5, 0.5], x2: [-0.5, 0.5]}}
  unsafe: {inequalities: ["x1 > 0.5"]}
  domain: {box: {x1: [-2, 2], x2: [-2, 2]}}
synthesis:   # cheap settings: the corpus runs in `make test`
  seed_traces: 20
  horizon: 5.0
  max_iterations: 3
  verifier_budget: {max_boxes: 30000, seconds: 60.0}   # boxes, not seconds, bind: deterministic
