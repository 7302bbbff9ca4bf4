# UNSAFE: a thin unsafe set written with a division, U = {1/x1 >= 1e6} = {0 < x1 <= 1e-6}
#   (interval division across x1 = 0 must be handled), in the basin of the stable flow x' = -x.
# Mechanism: every trajectory with x1 > 0 decays towards x1 = 0 and passes through U.
# Witness: x0 = (1, 0) in X0; x1 = e^-t; at t = 14, x1 = 8.3e-7 (in U).
symbarrier: 1
name: thin_reciprocal
states: [x1, x2]
dynamics: {x1: -x1, x2: -x2}
sets:
  initial: {ball: {center: [1, 0], radius: 0.1}}
  unsafe: {inequalities: ["1/x1 >= 1e6"]}
  domain: {box: {x1: [-2, 2], x2: [-2, 2]}}
synthesis:   # cheap settings: the corpus runs in `make test`
  seed_traces: 20
  horizon: 5.0
  max_iterations: 3
  verifier_budget: {max_boxes: 30000, seconds: 60.0}   # boxes, not seconds, bind: deterministic
