# UNSAFE: a discontinuous generator written with smooth-looking ops only: x2/sqrt(x2^2) is
#   sign(x2) (undefined at x2 = 0), so W = a sign(x2) + b x1^2 + c x2^2 + d can jump across
#   x2 = 0 (a check that only looks for atan2/abs/min/max in the basis does not see it).
# Mechanism: x1' = -0.01 x1, x2' = -0.01: states drift down through x2 = 0 from X0 into U;
#   W = x1^2 + x2^2 - 3 sign(x2) satisfies (a)-(c) with l = 0 and grad W . f < 0 on the upper
#   half of {W = 0} away from x2 = 0, while the trajectories cross {W <= 0} through the jump.
# Witness: x0 = (0, 0.9) in X0; x2 = 0.9 - 0.01 t; at t = 180, x = (0, -0.9) in U.
symbarrier: 1
name: sign_sqrt_basis
states: [x1, x2]
dynamics: {x1: -0.01*x1, x2: -0.01}
sets:
  initial: {box: {x1: [-0.2, 0.2], x2: [0.8, 1]}}
  unsafe: {box: {x1: [-0.2, 0.2], x2: [-1, -0.8]}}
  domain: {box: {x1: [-2, 2], x2: [-2, 2]}}
synthesis:
  template: custom
  basis: ["x2/sqrt(x2^2)", "x1^2", "x2^2", "1"]
  seed_traces: 20
  horizon: 5.0
  max_iterations: 3
  verifier_budget: {max_boxes: 30000, seconds: 60.0}   # boxes, not seconds, bind: deterministic
