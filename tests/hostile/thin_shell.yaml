# UNSAFE: a thin unsafe ring 0.49 <= x1^2 + x2^2 <= 0.49 + 1e-8 (width ~7e-9 in radius)
#   crossed by a contracting spiral.
# Mechanism: x1' = -0.1 x1 - x2, x2' = x1 - 0.1 x2 has r(t) = r0 e^(-0.1 t); every trajectory
#   from X0 (radius about 1.5) crosses the ring.
# Witness: x0 = (1.5, 0) in X0, t = 10 ln(1.5 / sqrt(0.490000005)) = 7.6214..., where
#   r^2 = 0.490000005 (inside U).
symbarrier: 1
name: thin_shell
states: [x1, x2]
dynamics: {x1: -0.1*x1 - x2, x2: x1 - 0.1*x2}
sets:
  initial: {ball: {center: [1.5, 0], radius: 0.1}}
  unsafe: {inequalities: ["x1^2 + x2^2 >= 0.49", "x1^2 + x2^2 <= 0.49 + 1e-8"]}
  domain: {box: {x1: [-2, 2], x2: [-2, 2]}}
synthesis:   # cheap settings: the corpus runs in `make test`
  seed_traces: 20
  horizon: 5.0
  max_iterations: 3
  verifier_budget: {max_boxes: 30000, seconds: 60.0}   # boxes, not seconds, bind: deterministic
