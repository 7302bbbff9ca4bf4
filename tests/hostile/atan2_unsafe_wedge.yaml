# UNSAFE: U is a thin wedge defined with atan2 right at its branch cut,
#   U = {atan2(x2, x1) >= 3.14} (angles in [3.14, pi], just above the negative x1 axis).
#   A set test that bounds atan2 smoothly across the cut misjudges boxes there.
# Mechanism: the spiral x1' = -0.2 x1 - x2, x2' = x1 - 0.2 x2 turns at angular rate 1, so the
#   trajectory from (1.5, 0) has angle t and is in the wedge for t in [3.14, pi].
# Witness: x0 = (1.5, 0) in X0, t = 3.1408, angle 3.1408 (in U), radius 1.5 e^(-0.628) = 0.80.
symbarrier: 1
name: atan2_unsafe_wedge
states: [x1, x2]
dynamics: {x1: -0.2*x1 - x2, x2: x1 - 0.2*x2}
sets:
  initial: {ball: {center: [1.5, 0], radius: 0.1}}
  unsafe: {inequalities: ["atan2(x2, x1) >= 3.14"]}
  domain: {box: {x1: [-2, 2], x2: [-2, 2]}}
synthesis:   # cheap settings: the corpus runs in `make test`
  seed_traces: 20
  horizon: 5.0
  max_iterations: 3
  verifier_budget: {max_boxes: 30000, seconds: 60.0}   # boxes, not seconds, bind: deterministic
