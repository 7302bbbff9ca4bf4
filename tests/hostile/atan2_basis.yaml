# UNSAFE (issue 11 item 4 reproducer): a custom generator basis with atan2(x2, x1 - 5), a
#   bearing whose branch cut (x2 = 0, x1 < 5) crosses the domain.  W jumps by 2 pi c across the
#   cut, so trajectories can leave {W <= l} through the jump without meeting {W = l}.
# Mechanism: x1' = 0, x2' = -0.01: every state drifts straight down through the cut, from X0
#   (top) into U (bottom).
# Witness: x0 = (0, 0.9) in X0; x2 = 0.9 - 0.01 t; at t = 180, x = (0, -0.9) in U.
symbarrier: 1
name: atan2_basis
states: [x1, x2]
dynamics: {x1: 0, x2: -0.01}
sets:
  initial: {box: {x1: [-0.2, 0.2], x2: [0.8, 1]}}
  unsafe: {box: {x1: [-0.2, 0.2], x2: [-1, -0.8]}}
  domain: {box: {x1: [-2, 2], x2: [-2, 2]}}
synthesis:
  template: custom
  basis: ["atan2(x2, x1 - 5)", "x1^2", "x2^2", "1"]
  seed_traces: 20
  horizon: 5.0
  max_iterations: 3
  verifier_budget: {max_boxes: 30000, seconds: 60.0}   # boxes, not seconds, bind: deterministic
