# UNSAFE: an "if_else" built from min/max ramps of slope 1e8: s(x2) = 1 on the plateau
#   0.3 + 1e-8 <= x2 <= 0.3 + 1e-6 and 0 outside 0.3 <= x2 <= 0.3 + 1.01e-6.
# Mechanism: x1' = -x1 + 2 x1 s(x2), x2' = 0: on the plateau x1' = x1 (fast escape), elsewhere
#   x1' = -x1.
# Witness: x0 = (0.3, 0.3000005) in X0 (s = 1); x1 = 0.3 e^t; at t = 3, x1 = 6.03 (in U).
symbarrier: 1
name: minmax_switch
states: [x1, x2]
dynamics:
  x1: -x1 + 2*x1*(min(1, max(0, 1e8*(x2 - 0.3))) - min(1, max(0, 1e8*(x2 - 0.3 - 1e-6))))
  x2: 0
sets:
  initial: {ball: {center: [0, 0], radius: 0.5}}
  unsafe: {outside_box: {x1: [-2, 2], x2: [-2, 2]}}
  domain: {box: {x1: [-2, 2], x2: [-2, 2]}}
synthesis:   # cheap settings: the corpus runs in `make test`
  seed_traces: 20
  horizon: 5.0
  max_iterations: 3
  verifier_budget: {max_boxes: 30000, seconds: 60.0}   # boxes, not seconds, bind: deterministic
