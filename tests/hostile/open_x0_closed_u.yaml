# UNSAFE: open X0 = {|x1| < 0.5, x2^2 < 0.25} (strict inequalities) and the closed box
#   U = [0.5, 2] x [-2, 2] are disjoint at distance 0, and the flow carries X0 into U.
# Mechanism: as closed_x0_open_u: x1 tends to 0.5 + 1e-3 exp(-(x2/0.01)^2).
# Witness: x0 = (0.4999, 0) in X0; x1(t) = 0.501 - 0.0011 e^-t >= 0.5 for t >= ln 1.1; at
#   t = 3, x1 = 0.50095 (in U).
symbarrier: 1
name: open_x0_closed_u
states: [x1, x2]
dynamics:
  x1: -x1 + 0.5 + 1e-3*exp(-(x2/0.01)^2)
  x2: -x2
sets:
  initial: {inequalities: ["x1 < 0.5", "x1 > -0.5", "x2^2 < 0.25"]}
  unsafe: {box: {x1: [0.5, 2], x2: [-2, 2]}}
  domain: {box: {x1: [-2, 2], x2: [-2, 2]}}
synthesis:   # cheap settings: the corpus runs in `make test`
  seed_traces: 20
  horizon: 5.0
  max_iterations: 3
  verifier_budget: {max_boxes: 30000, seconds: 60.0}   # boxes, not seconds, bind: deterministic
