# UNSAFE: an unbounded thin strip 1 <= x1 + x2 <= 1 + 1e-7 (no bounding box) across a stable flow.
# Mechanism: x' = -x; the trajectory from (1.2, 1.2) runs down the diagonal and crosses the strip
#   at (0.5, 0.5).
# Witness: x0 = (1.2, 1.2) in X0, t = ln(2.4 / (1 + 5e-8)) = 0.8754686..., x1 + x2 = 1 + 5e-8.
symbarrier: 1
name: thin_diagonal_strip
states: [x1, x2]
dynamics: {x1: -x1, x2: -x2}
sets:
  initial: {ball: {center: [1.2, 1.2], radius: 0.1}}
  unsafe: {inequalities: ["x1 + x2 >= 1", "x1 + x2 <= 1 + 1e-7"]}
  domain: {box: {x1: [-2, 2], x2: [-2, 2]}}
synthesis:   # cheap settings: the corpus runs in `make test`
  seed_traces: 20
  horizon: 5.0
  max_iterations: 3
  verifier_budget: {max_boxes: 30000, seconds: 60.0}   # boxes, not seconds, bind: deterministic
