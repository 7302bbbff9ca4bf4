# UNSAFE: U is a segment of zero width, {x1 = 1, x2 <= 0} (two inequalities x1 >= 1, x1 <= 1),
#   and it holds the attracting equilibrium (1, -0.5).
# Mechanism: x1' = 1 - x1 keeps x1 = 1 invariant and x2' = -x2 - 0.5 pulls x2 to -0.5.
# Witness: x0 = (1, 1) in X0; x(t) = (1, -0.5 + 1.5 e^-t); at t = 2, x = (1, -0.297) in U
#   (x1 stays exactly 1.0 in floating point since 1 - 1 = 0).
symbarrier: 1
name: zero_width_segment
states: [x1, x2]
dynamics: {x1: 1 - x1, x2: -x2 - 0.5}
sets:
  initial: {ball: {center: [1, 1], radius: 0.1}}
  unsafe: {inequalities: ["x1 >= 1", "x1 <= 1", "x2 <= 0"]}
  domain: {box: {x1: [-2, 2], x2: [-2, 2]}}
synthesis:   # cheap settings: the corpus runs in `make test`
  seed_traces: 20
  horizon: 5.0
  max_iterations: 3
  verifier_budget: {max_boxes: 30000, seconds: 60.0}   # boxes, not seconds, bind: deterministic
