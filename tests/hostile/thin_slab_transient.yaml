# UNSAFE: a stable but non-normal linear loop whose transient carries X0 through a thin slab
#   U = {1.5 <= x1 <= 1.5 + 1e-7, |x2| <= 0.5} (inequalities: no bounding box, not sampleable).
#   Any invariant ellipse around X0 must contain the transient, and so meets U: the guard is
#   the unsafe query (W > l on U), which must find a 1e-7-thin set.
# Mechanism: x1' = -x1 + 10 x2, x2' = -x2 (eigenvalues -1, -1); from (0, 0.5),
#   x1 = 5 t e^-t rises to 5/e = 1.84 at t = 1 before decaying.
# Witness: x0 = (0, 0.5) in X0; at t = 0.48940225912984187 (root of 5 t e^-t = 1.5 + 5e-8),
#   x = (1.50000005, 0.3065) in U.
symbarrier: 1
name: thin_slab_transient
states: [x1, x2]
dynamics: {x1: -x1 + 10*x2, x2: -x2}
sets:
  initial: {ball: {center: [0, 0], radius: 0.5}}
  unsafe: {inequalities: ["x1 >= 1.5", "x1 <= 1.5 + 1e-7", "x2^2 <= 0.25"]}
  domain: {box: {x1: [-3, 3], x2: [-3, 3]}}
synthesis:   # cheap settings: the corpus runs in `make test`
  seed_traces: 20
  horizon: 5.0
  max_iterations: 3
  verifier_budget: {max_boxes: 30000, seconds: 60.0}   # boxes, not seconds, bind: deterministic
