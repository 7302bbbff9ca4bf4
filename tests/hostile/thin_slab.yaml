# UNSAFE: a thin unsafe slab (width 1e-7) across the path of a stable linear flow.
# Mechanism: x' = -x moves every state straight towards the origin, so the trajectory from
#   (1.5, 0) runs along x2 = 0 through x1 = 0.5, where U = {0.5 <= x1 <= 0.5 + 1e-7,
#   x2^2 <= 0.04} lies.  U has no bounding box (inequalities), so it cannot be sampled.
# Witness: x0 = (1.5, 0) in X0, t = ln(1.5 / (0.5 + 5e-8)) = 1.0986121886..., x(t) =
#   (0.50000005, 0) in U.
symbarrier: 1
name: thin_slab
states: [x1, x2]
dynamics: {x1: -x1, x2: -x2}
sets:
  initial: {ball: {center: [1.5, 0], radius: 0.1}}
  unsafe: {inequalities: ["x1 >= 0.5", "x1 <= 0.5 + 1e-7", "x2^2 <= 0.04"]}
  domain: {box: {x1: [-2, 2], x2: [-2, 2]}}
synthesis:   # cheap settings: the corpus runs in `make test`
  seed_traces: 20
  horizon: 5.0
  max_iterations: 3
  verifier_budget: {max_boxes: 30000, seconds: 60.0}   # boxes, not seconds, bind: deterministic
